"""The group seam (:mod:`sasaki.group`, ``templates/c/kernels/group_so3.h``).

* the laws of a Lie group and of its exp, log and Jacobians, checked numerically
  on random elements of :class:`~sasaki.group.SO3`: exp and log inverse to each
  other, ``J J^{-1} = I``, ``J_r`` and ``J_l`` against central finite differences
  of ``log(exp(x)^{-1} exp(x + h d))`` and ``log(exp(x + h d) exp(x)^{-1})``,
  compose / inverse / between, the adjoint, the geodesic, re-orthonormalisation,
  the inertia blend;
* the single-element fast paths against the vectorised methods;
* the C header's ``grp_*`` functions, through the generated library's
  ``<name>_group_p``, against the Python ones;
* the solver's call sites reach the group only through the seam.
"""
from __future__ import annotations

import ctypes
import re
from pathlib import Path

import _bvp_helpers as H
import numpy as np
import pytest

from sasaki.group import DEFAULT_GROUP, SO3, Group

REPO = Path(__file__).resolve().parents[1]
G = SO3()
RNG_SEED = 20260425


def _vectors(n: int, max_angle: float, seed: int = RNG_SEED) -> np.ndarray:
    """``n`` algebra vectors with angles spread over ``(0, max_angle)``, random axes."""
    rng = np.random.default_rng(seed)
    axes = rng.normal(size=(n, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    return axes * rng.uniform(1e-6, max_angle, size=(n, 1))


def _elements(n: int, seed: int = RNG_SEED + 1) -> np.ndarray:
    return G.exp(_vectors(n, np.pi - 1e-3, seed))


def test_so3_is_a_group_of_the_seam():
    assert isinstance(G, Group) and isinstance(DEFAULT_GROUP, Group)
    assert (G.dim, G.n_mat, G.matrix_shape) == (3, 9, (3, 3))
    assert G.identity().shape == G.matrix_shape
    y = np.arange(12.0)
    assert np.array_equal(G.element(y), y[:9].reshape(3, 3))


def test_exp_and_log_are_inverse():
    x = _vectors(200, np.pi - 1e-6)
    assert np.abs(G.log(G.exp(x)) - x).max() <= 1e-10
    g = _elements(200)
    assert np.abs(G.exp(G.log(g)) - g).max() <= 1e-13
    assert np.abs(np.linalg.norm(G.log(g), axis=-1)).max() <= np.pi
    assert np.abs(G.exp(np.zeros(3)) - G.identity()).max() == 0.0


def test_compose_inverse_between_identity():
    g, h, k = _elements(50, 1), _elements(50, 2), _elements(50, 3)
    eye = G.identity()
    assert np.abs(G.compose(g, G.inverse(g)) - eye).max() <= 1e-14
    assert np.abs(G.compose(G.inverse(g), g) - eye).max() <= 1e-14
    assert np.abs(G.compose(G.compose(g, h), k) - G.compose(g, G.compose(h, k))).max() <= 1e-14
    assert np.abs(G.compose(g, eye) - g).max() == 0.0
    assert np.abs(G.compose(g, G.between(g, h)) - h).max() <= 1e-14
    # exp is a homomorphism on one axis
    x = _vectors(50, 1.0)
    assert np.abs(G.compose(G.exp(0.3 * x), G.exp(0.7 * x)) - G.exp(x)).max() <= 1e-14


def test_jacobians_times_their_inverses_are_the_identity():
    x = _vectors(200, 2 * np.pi - 0.5)
    eye = np.eye(G.dim)
    for J, Ji in ((G.right_jacobian, G.right_jacobian_inv),
                  (G.left_jacobian, G.left_jacobian_inv)):
        assert np.abs(J(x) @ Ji(x) - eye).max() <= 1e-12
        assert np.abs(Ji(x) @ J(x) - eye).max() <= 1e-12
    assert np.abs(G.left_jacobian(x) - G.right_jacobian(-x)).max() <= 1e-15


@pytest.mark.parametrize("side", ["right", "left"])
def test_jacobians_against_central_differences(side):
    """``J_r(x) d = d/dh log(exp(x)^{-1} exp(x + h d))`` and ``J_l(x) d = d/dh
    log(exp(x + h d) exp(x)^{-1})`` at ``h = 0``, by central differences (error
    O(h^2) ~ 1e-10 at h = 1e-5, plus rounding ~1e-16 / h)."""
    h = 1e-5
    xs, ds = _vectors(40, np.pi - 0.1, 7), _vectors(40, 1.0, 8)
    for x, d in zip(xs, ds):
        E = G.exp(x)

        def chart(e, E=E):
            if side == "right":
                return G.log(G.between(E, G.exp(e)))
            return G.log(G.compose(G.exp(e), G.inverse(E)))

        fd = (chart(x + h * d) - chart(x - h * d)) / (2 * h)
        J = G.right_jacobian(x) if side == "right" else G.left_jacobian(x)
        assert np.abs(fd - J @ d).max() <= 1e-8, (x, d)


def test_adjoint_conjugates_the_exponential():
    g, x = _elements(50, 4), _vectors(50, 2.0, 5)
    lhs = G.compose(G.compose(g, G.exp(x)), G.inverse(g))
    rhs = G.exp((G.adjoint(g) @ x[..., None])[..., 0])
    assert np.abs(lhs - rhs).max() <= 1e-13


def test_geodesic_joins_its_ends_along_one_exponential():
    g, h = _elements(30, 9), _elements(30, 10)
    for a, b in zip(g, h):
        assert np.abs(G.geodesic(a, b, 0.0) - a).max() <= 1e-15
        assert np.abs(G.geodesic(a, b, 1.0) - b).max() <= 1e-13
        x = G.log(G.between(a, b))
        mid = G.geodesic(a, b, 0.5)
        assert np.abs(G.log(G.between(a, mid)) - 0.5 * x).max() <= 1e-13


def test_reorthonormalise_is_quadratic_toward_the_group():
    g = _elements(20, 11)
    rng = np.random.default_rng(12)
    for eps in (1e-4, 1e-6):
        near = g + eps * rng.normal(size=g.shape)
        before = np.abs(np.swapaxes(near, -1, -2) @ near - np.eye(3)).max()
        out = G.reorthonormalise(near)
        after = np.abs(np.swapaxes(out, -1, -2) @ out - np.eye(3)).max()
        assert before >= eps and after <= 10 * before**2 + 1e-15, (eps, before, after)
    assert np.abs(G.reorthonormalise(g) - g).max() <= 1e-15


def test_blend_inertia_runs_from_the_isotropic_body_to_J():
    J = np.array([[2.0, 0.1, 0.0], [0.1, 3.0, 0.2], [0.0, 0.2, 5.0]])
    assert np.array_equal(G.blend_inertia(J, 1.0), J)
    assert np.array_equal(G.blend_inertia(J, 0.0), np.eye(3) * (10.0 / 3.0))
    for s in (0.25, 0.5, 0.75):
        Js = G.blend_inertia(J, s)
        assert abs(np.trace(Js) - np.trace(J)) <= 1e-14
        assert np.linalg.eigvalsh(Js).min() > 0


def test_fast_paths_agree_with_the_vectorised_methods():
    for x in _vectors(100, 2 * np.pi - 0.5, 13):
        for one, many in ((G.exp1, G.exp), (G.right_jacobian1, G.right_jacobian),
                          (G.right_jacobian_inv1, G.right_jacobian_inv),
                          (G.left_jacobian_inv1, G.left_jacobian_inv)):
            assert np.abs(one(x) - many(x)).max() <= 1e-13


# ---------------------------------------------------------------------------
# The C seam (kernels/group_so3.h) through the generated library
# ---------------------------------------------------------------------------
_OPS = {"sizes": 0, "exp": 1, "log": 2, "jr_inv": 3, "jl_inv": 4, "between": 5,
        "rmul_exp": 6, "adjoint": 7, "reorthonormalise": 8}


@pytest.fixture(scope="module")
def c_group():
    """``op(name, a, b=None, size=9) -> out`` of the cubic's ``cubic_group_p``."""
    s = H.system("cubic")
    if s.clib is None:
        pytest.skip("the C seam needs the C backend")
    fn = getattr(s.clib.lib, f"{s.clib.name}_group_p")
    fn.argtypes = [ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]
    fn.restype = ctypes.c_int

    def op(name, a, b=None, size=9):
        a = np.ascontiguousarray(a, dtype=np.float64)
        b = np.ascontiguousarray(np.zeros(9) if b is None else b, dtype=np.float64)
        out = np.full(size, np.nan)
        rc = fn(_OPS[name], a.ctypes.data, b.ctypes.data, out.ctypes.data)
        assert rc == 0, (name, rc)
        return out

    op.raw = fn
    return op


def test_c_seam_sizes_are_the_python_groups(c_group):
    assert c_group("sizes", np.zeros(9), size=2).tolist() == [G.dim, G.n_mat]


def test_c_seam_rejects_an_unknown_operation(c_group):
    from sasaki.status import Status

    a, out = np.zeros(9), np.zeros(9)
    rc = c_group.raw(99, a.ctypes.data, a.ctypes.data, out.ctypes.data)
    assert rc == int(Status.BAD_ARGUMENTS)


def test_c_seam_matches_the_python_group(c_group):
    xs = _vectors(60, np.pi - 1e-3, 21)
    gs, hs = _elements(60, 22), _elements(60, 23)
    for x, g, h in zip(xs, gs, hs):
        assert np.abs(c_group("exp", x) - G.exp(x).ravel()).max() <= 1e-15
        assert np.abs(c_group("log", g, size=3) - G.log(g)).max() <= 1e-13
        assert np.abs(c_group("jr_inv", x) - G.right_jacobian_inv(x).ravel()).max() <= 1e-13
        assert np.abs(c_group("jl_inv", x) - G.left_jacobian_inv(x).ravel()).max() <= 1e-13
        assert np.abs(c_group("between", g, h) - G.between(g, h).ravel()).max() <= 1e-15
        want = G.compose(g, G.exp(x)).ravel()
        assert np.abs(c_group("rmul_exp", g, x) - want).max() <= 1e-15
        assert np.abs(c_group("adjoint", g) - G.adjoint(g).ravel()).max() == 0.0
        near = g + 1e-6 * np.outer(x, x)
        want = G.reorthonormalise(near).ravel()
        assert np.abs(c_group("reorthonormalise", near) - want).max() <= 1e-15


def test_c_seam_log_near_pi_matches(c_group):
    """Both logs read the axis from the symmetric part near pi (each with its own
    switch point), so they agree to rounding there too."""
    for x in _vectors(40, 1.0, 31):
        n = x / np.linalg.norm(x)
        for angle in (np.pi - 1e-9, np.pi - 1e-4, 0.8 * np.pi):
            g = G.exp(angle * n)
            assert np.abs(c_group("log", g, size=3) - G.log(g)).max() <= 1e-9


# ---------------------------------------------------------------------------
# The call sites use the seam
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("path", ["sasaki/bvp/shooting.py", "sasaki/bvp/instance.py",
                                  "sasaki/bvp/paths.py", "sasaki/bvp/flat.py"])
def test_solver_modules_reach_the_group_only_through_the_seam(path):
    """No ``so3.`` call; the group is ``DEFAULT_GROUP`` or a problem's ``.G`` (its
    ``ProblemSpec``'s group)."""
    text = (REPO / path).read_text()
    assert not re.search(r"\bso3\.", text), path
    assert re.search(r"DEFAULT_GROUP|\.G\b", text), path


def test_shooting_kernel_calls_the_group_by_the_seams_names():
    shoot = (REPO / "templates" / "c" / "kernels" / "shoot.h").read_text()
    assert not re.search(r"\bso3_\w+\(", shoot)
    for name in ("grp_log", "grp_between", "grp_rmul_exp", "grp_adjoint", "grp_jr_inv",
                 "grp_jl_inv"):
        assert f"{name}(" in shoot, name
    header = (REPO / "templates" / "c" / "kernels" / "group_so3.h").read_text()
    assert "#define GRP_DIM 3" in header and "#define GRP_NMAT 9" in header


# ---------------------------------------------------------------------------
# The group of a system
# ---------------------------------------------------------------------------
def test_group_of_every_system():
    from sasaki.errors import InputError
    from sasaki.group import SE2, SE3, group_of
    from sasaki.layouts import GROUP_OF, LAYOUTS

    assert isinstance(group_of("cubic"), SO3) and isinstance(group_of("tracking_cubic"), SO3)
    assert isinstance(group_of("se3_cubic"), SE3) and isinstance(group_of("se2_quintic"), SE2)
    for name in LAYOUTS:
        G = group_of(name)
        assert isinstance(G, Group) and type(G).__name__ == GROUP_OF[name]
        assert LAYOUTS[name][0][1] == G.n_mat, name  # the group field leads the state
    with pytest.raises(InputError, match="'se4_cubic'"):
        group_of("se4_cubic")
