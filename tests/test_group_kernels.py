"""The group headers of the C kernels (``templates/c/kernels/group_{so3,se3,se2}.h``,
``so3.h``, ``lie_series.h``) on their own, through ``tests/c/group_harness.c``.

* each header compiles as warning-free C99 (``-Wall -Wextra -Werror -pedantic``);
* every ``grp_*`` function of SE(3) and SE(2) against its Python twin
  (:class:`sasaki.group.SE3`, :class:`~sasaki.group.SE2`), against
  ``scipy.linalg.expm`` of the 4x4 / 3x3 matrix, and against central finite
  differences, with angles near 0 and near pi;
* the integrators' step primitives (``grp_factor_exp``, ``grp_factor_tangent``,
  ``grp_dexpinv`` and its tangent) on all three groups: the factor's adjoint and
  right Jacobian against the group's, dexp^{-1} against ``J_r(u)^{-1} w`` (exact on
  SO(3), the Bernoulli series through ``ad_u^8`` on SE(3) and SE(2)) and its two
  Jacobians against finite differences of the C function itself.
"""
from __future__ import annotations

import ctypes
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import expm

from sasaki import se2, se3, so3
from sasaki.backends import build
from sasaki.group import SE2, SE3, SO3

REPO = Path(__file__).resolve().parents[1]
KERNEL_DIR = REPO / "templates" / "c" / "kernels"
HARNESS = REPO / "tests" / "c" / "group_harness.c"
STRICT_CFLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2")
HAVE_CC = build.have_compiler() and os.environ.get("SASAKI_BACKEND", "auto") != "numpy"
pytestmark = pytest.mark.skipif(not HAVE_CC, reason="no C compiler (or SASAKI_BACKEND=numpy)")

#: group -> (Python twin, hat map, the headers the harness includes, in order)
GROUPS = {
    "SO3": (SO3(), so3.hat, ("so3.h", "group_so3.h")),
    "SE3": (SE3(), se3.hat, ("so3.h", "group_se3.h", "lie_series.h")),
    "SE2": (SE2(), se2.hat, ("group_se2.h", "lie_series.h")),
}
_OPS = {"sizes": 0, "exp": 1, "log": 2, "jr_inv": 3, "jl_inv": 4, "between": 5,
        "rmul_exp": 6, "adjoint": 7, "reorthonormalise": 8, "mul": 9, "factor": 10,
        "factor_tangent": 11, "dexpinv": 12, "dexpinv_tangent": 13, "dexpinv_plain": 14}


class Harness:
    """``op(name, a, b=None) -> out`` of one group's ``grp_harness``; ``dense``: with the
    group's ``GRP_AD_LOWER`` undefined (lie_series.h's dense Horner sums)."""

    def __init__(self, group: str, dense: bool = False):
        G, _, headers = GROUPS[group]
        source = f"#define GROUP_{group} 1\n" + HARNESS.read_text()
        for h in ("so3.h", "group_so3.h", "group_se3.h", "group_se2.h", "lie_series.h"):
            text = (KERNEL_DIR / h).read_text() if h in headers else ""
            if dense and h == "lie_series.h" and text:
                text = "#undef GRP_AD_LOWER\n" + text
            source = source.replace(f'#include "{h}"', text)
        tag = f"group_harness_{group.lower()}{'_dense' if dense else ''}"
        self.lib = ctypes.CDLL(str(build.build_shared(source, tag)))
        self.fn = self.lib.grp_harness
        self.fn.argtypes = [ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]
        self.fn.restype = ctypes.c_int
        self.G = G

    def __call__(self, name, a, b=None, size=64):
        a = np.ascontiguousarray(np.ravel(a), dtype=np.float64)
        b = np.ascontiguousarray(np.zeros(48) if b is None else np.ravel(b), dtype=np.float64)
        out = np.full(128, np.nan)  # room for the largest result, 16 + 2 * 36
        rc = self.fn(_OPS[name], a.ctypes.data, b.ctypes.data, out.ctypes.data)
        assert rc == 0, (name, rc)
        return out[:size]


@pytest.fixture(scope="module", params=list(GROUPS))
def grp(request):
    return request.param, Harness(request.param)


def _twists(group: str, n: int, max_angle: float, seed: int, scale: float = 1.0) -> np.ndarray:
    """``n`` twists whose rotation angles spread over ``(0, max_angle)`` (plus a
    translation of size ~``scale``)."""
    rng = np.random.default_rng(seed)
    d = GROUPS[group][0].dim
    x = scale * rng.normal(size=(n, d))
    r = 3 if group != "SE2" else 1
    axes = rng.normal(size=(n, r))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    x[:, :r] = axes * rng.uniform(0.01 * max_angle, max_angle, size=(n, 1))
    return x


def _elements(group: str, n: int, seed: int) -> np.ndarray:
    return GROUPS[group][0].exp(_twists(group, n, np.pi - 1e-3, seed, 2.0))


@pytest.mark.parametrize("group", list(GROUPS))
def test_group_header_compiles_standalone(group, tmp_path):
    """Each group header, after what it builds on, is warning-free C99 with every
    function used (the harness calls them all)."""
    cmd = [*build.compiler(), *STRICT_CFLAGS, f"-DGROUP_{group}", f"-I{KERNEL_DIR}", "-c",
           str(HARNESS), "-o", str(tmp_path / "h.o")]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0 and r.stderr == "", f"{' '.join(cmd)}\n{r.stderr}"


def test_sizes_are_the_python_groups(grp):
    name, op = grp
    assert op("sizes", np.zeros(1), size=2).tolist() == [op.G.dim, op.G.n_mat]


def test_exp_against_expm_and_the_python_twin(grp):
    name, op = grp
    G, hat, _ = GROUPS[name]
    for max_angle, seed in ((1e-4, 1), (1.0, 2), (np.pi - 1e-6, 3), (3.0 * np.pi, 4)):
        for x in _twists(name, 25, max_angle, seed, 2.0):
            E = op("exp", x, size=G.n_mat)
            assert np.abs(E - expm(hat(x)).ravel()).max() <= 1e-13 * max(1.0, abs(x).max())
            assert np.abs(E - G.exp(x).ravel()).max() <= 1e-14 * max(1.0, abs(x).max())


def test_log_inverts_exp_near_zero_and_near_pi(grp):
    name, op = grp
    G = op.G
    for max_angle, seed in ((1e-7, 5), (1e-3, 6), (2.0, 7)):
        for x in _twists(name, 25, max_angle, seed, 2.0):
            assert np.abs(op("log", G.exp(x), size=G.dim) - x).max() <= 1e-13
    r = 3 if name != "SE2" else 1
    rng = np.random.default_rng(8)
    for angle in (np.pi - 1e-9, np.pi - 1e-4, 0.8 * np.pi):
        for _ in range(15):
            x = 2.0 * rng.normal(size=G.dim)
            axis = rng.normal(size=r)
            x[:r] = angle * axis / np.linalg.norm(axis)
            g = G.exp(x)
            out = op("log", g, size=G.dim)
            assert np.abs(out - G.log(g)).max() <= 1e-8, (angle, x)
            assert np.abs(op("exp", out, size=G.n_mat) - g.ravel()).max() <= 1e-12


def test_jacobian_inverses_against_the_python_twin_and_finite_differences(grp):
    """``J_r(x) d = d/dh log(exp(x)^{-1} exp(x + h d))``, ``J_l(x) d = d/dh log(exp(x + h
    d) exp(x)^{-1})`` (central differences, error ~1e-9): the C inverses times them."""
    name, op = grp
    G = op.G
    h = 1e-5
    eye = np.eye(G.dim)
    for x in np.concatenate([_twists(name, 15, 1e-4, 9), _twists(name, 15, np.pi - 0.1, 10)]):
        Jri = op("jr_inv", x, size=G.dim**2).reshape(G.dim, G.dim)
        Jli = op("jl_inv", x, size=G.dim**2).reshape(G.dim, G.dim)
        assert np.abs(Jri - G.right_jacobian_inv(x)).max() <= 1e-13
        assert np.abs(Jli - G.left_jacobian_inv(x)).max() <= 1e-13
        E = G.exp(x)
        fr, fl = np.empty((G.dim, G.dim)), np.empty((G.dim, G.dim))
        for k in range(G.dim):
            d = h * eye[k]
            fr[:, k] = (G.log(G.between(E, G.exp(x + d)))
                        - G.log(G.between(E, G.exp(x - d)))) / (2 * h)
            fl[:, k] = (G.log(G.compose(G.exp(x + d), G.inverse(E)))
                        - G.log(G.compose(G.exp(x - d), G.inverse(E)))) / (2 * h)
        assert np.abs(Jri @ fr - eye).max() <= 1e-8, x
        assert np.abs(Jli @ fl - eye).max() <= 1e-8, x


def test_products_adjoint_and_reorthonormalise_against_the_python_twin(grp):
    name, op = grp
    G = op.G
    gs, hs = _elements(name, 30, 11), _elements(name, 30, 12)
    xs = _twists(name, 30, 2.0, 13, 2.0)
    for g, h, x in zip(gs, hs, xs):
        n, d2 = G.n_mat, G.dim**2
        assert np.abs(op("between", g, h, size=n) - G.between(g, h).ravel()).max() <= 1e-14
        assert np.abs(op("mul", g, h, size=n) - G.compose(g, h).ravel()).max() <= 1e-14
        want = G.compose(g, G.exp(x)).ravel()
        assert np.abs(op("rmul_exp", g, x, size=n) - want).max() <= 1e-13
        Ad = op("adjoint", g, size=d2).reshape(G.dim, G.dim)
        assert np.abs(Ad - G.adjoint(g)).max() <= 1e-15
        # Ad_g x is the conjugation: g exp(x) g^{-1} = exp(Ad_g x)
        lhs = G.compose(G.compose(g, G.exp(x)), G.inverse(g))
        assert np.abs(G.exp(Ad @ x) - lhs).max() <= 1e-12
        rng = np.random.default_rng(14)
        near = g + 1e-6 * rng.normal(size=g.shape)
        out = op("reorthonormalise", near, size=n).reshape(G.matrix_shape)
        assert np.abs(out - G.reorthonormalise(near)).max() <= 1e-15
        # quadratic toward the group: 1e-6 off, ~1e-11 after one step
        k = 3 if name == "SO3" else G.matrix_shape[0] - 1
        R = out[:k, :k]
        assert np.abs(R.T @ R - np.eye(k)).max() <= 1e-10
        if name != "SO3":
            assert np.array_equal(out[k], np.eye(k + 1)[k])


def test_step_factor_is_exp_its_inverse_adjoint_and_right_jacobian(grp):
    """``grp_factor_exp``: ``exp(a)``, ``Ad_{exp(-a)}`` and ``J_r(a)``; its tangent
    transport ``Ad th + J_r da`` is the derivative of ``log(E0^{-1} g exp(a))`` for
    ``g = E0 exp(s th)``, ``a + s da`` (a central difference in ``s``)."""
    name, op = grp
    G = op.G
    n, d, d2 = G.n_mat, G.dim, G.dim**2
    rng = np.random.default_rng(15)
    for a in np.concatenate([_twists(name, 10, 1e-5, 16), _twists(name, 10, 2.5, 17, 1.5)]):
        out = op("factor", a, size=n + 2 * d2)
        E, Ad, Jr = out[:n], out[n:n + d2].reshape(d, d), out[n + d2:].reshape(d, d)
        assert np.abs(E - G.exp(a).ravel()).max() <= 1e-14 * max(1.0, abs(a).max())
        assert np.abs(Ad - G.adjoint(G.exp(-a))).max() <= 1e-13
        assert np.abs(Jr - G.right_jacobian(a)).max() <= 1e-13
        th, da = rng.normal(size=d), rng.normal(size=d)
        got = op("factor_tangent", a, np.concatenate([th, da]), size=d)
        assert np.abs(got - (Ad @ th + Jr @ da)).max() <= 1e-13
        base, s = G.exp(a), 1e-6

        def moved(s, a=a, th=th, da=da, base=base):
            return G.log(G.between(base, G.compose(G.exp(s * th), G.exp(a + s * da))))

        fd = (moved(s) - moved(-s)) / (2 * s)
        assert np.abs(fd - got).max() <= 1e-7, a


def test_dexpinv_is_the_right_jacobian_inverse_and_its_jacobians(grp):
    """``K = J_r(u)^{-1} w``: on SO(3) in closed form (to rounding), on SE(3) and SE(2)
    the Bernoulli series through ``ad_u^8`` (truncation ``O(|u|^10)``: at ``|u| <= 0.5``
    below 1e-9 of ``|w|``, falling by ~2^10 when ``u`` halves); ``dK/dw``, ``dK/du``
    against central differences of the C ``K``, and the in-place tangent."""
    name, op = grp
    G = op.G
    d, d2 = G.dim, G.dim**2
    rng = np.random.default_rng(18)
    errs = {}
    for scale in (0.5, 0.25):
        errs[scale] = 0.0
        for u in _twists(name, 20, scale, 19, scale):
            w = rng.normal(size=d)
            out = op("dexpinv", u, w, size=d + 2 * d2)
            K, Ji, D = out[:d], out[d:d + d2].reshape(d, d), out[d + d2:].reshape(d, d)
            assert np.array_equal(op("dexpinv_plain", u, w, size=d), K) or name == "SO3"
            errs[scale] = max(errs[scale], np.abs(K - G.right_jacobian_inv(u) @ w).max())
            h = 1e-6
            fw = np.empty((d, d))
            fu = np.empty((d, d))
            for k in range(d):
                e = h * np.eye(d)[k]
                fw[:, k] = (op("dexpinv", u, w + e, size=d)
                            - op("dexpinv", u, w - e, size=d)) / (2 * h)
                fu[:, k] = (op("dexpinv", u + e, w, size=d)
                            - op("dexpinv", u - e, w, size=d)) / (2 * h)
            assert np.abs(Ji - fw).max() <= 1e-8
            assert np.abs(D - fu).max() <= 1e-8
            dw, du = rng.normal(size=d), rng.normal(size=d)
            got = op("dexpinv_tangent", u, np.concatenate([w, dw, du]), size=d)
            assert np.abs(got - (Ji @ dw + D @ du)).max() <= 1e-14
    if name == "SO3":
        assert errs[0.5] <= 1e-14
    else:
        assert errs[0.5] <= 1e-9 and 1e-15 < errs[0.5]
        assert errs[0.25] <= errs[0.5] / 200 or errs[0.25] <= 1e-15, errs
    # at u = 0 the slope is the velocity itself
    w = rng.normal(size=d)
    assert np.array_equal(op("dexpinv", np.zeros(d), w, size=d), w)


def test_block_lower_horner_of_se3_gives_the_dense_sums_values():
    """SE(3)'s ad is block lower triangular (``GRP_AD_LOWER``): lie_series.h's Horner
    sums then skip the zero blocks' products, and ``grp_ad`` fills ``ad_u`` directly.
    The same nonzero products in the same order: ``K``, ``dK/dw``, ``dK/du`` and the
    tangent equal the dense sums' (``GRP_AD_LOWER`` undefined) exactly, at angles from
    small to near pi and translations up to 10."""
    assert "#define GRP_AD_LOWER 3" in (KERNEL_DIR / "group_se3.h").read_text()
    blocks, dense = Harness("SE3"), Harness("SE3", dense=True)
    rng = np.random.default_rng(61)
    for scale in (1e-3, 0.5, 3.0):
        for u in _twists("SE3", 20, scale, 62, 10.0 * scale):
            b = rng.normal(size=18)
            for name, size in (("dexpinv", 6 + 72), ("dexpinv_tangent", 6)):
                got, want = blocks(name, u, b, size=size), dense(name, u, b, size=size)
                assert np.all(got == want), (name, u, np.abs(got - want).max())


@pytest.mark.parametrize("system, group", [("se3_geodesic", "SE3"), ("se2_cubic", "SE2")])
def test_generated_systems_export_their_groups_seam(system, group):
    """``<name>_group_p`` of a generated SE(3) / SE(2) system (kernels/group_se3.h or
    group_se2.h pasted by the template): its sizes and operations are the group's."""
    import _toy_systems as toys

    from sasaki.dynamics import load_system

    if not (toys.generated_dir() / f"c_{system}.c").is_file():
        pytest.skip(f"generated/c_{system}.c not present (make derive)")
    s = load_system(system, backend="c")
    fn = getattr(s.clib.lib, f"{s.clib.name}_group_p")
    fn.argtypes = [ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]
    fn.restype = ctypes.c_int
    G = GROUPS[group][0]
    assert s.group == G

    def op(name, a, b=None, size=64):
        a = np.ascontiguousarray(np.ravel(a), dtype=np.float64)
        b = np.ascontiguousarray(np.zeros(48) if b is None else np.ravel(b), dtype=np.float64)
        out = np.full(128, np.nan)
        assert fn(_OPS[name], a.ctypes.data, b.ctypes.data, out.ctypes.data) == 0
        return out[:size]

    assert op("sizes", np.zeros(1), size=2).tolist() == [G.dim, G.n_mat]
    for x, g in zip(_twists(group, 10, 3.0, 41, 2.0), _elements(group, 10, 42)):
        assert np.abs(op("exp", x, size=G.n_mat) - G.exp(x).ravel()).max() <= 1e-13
        assert np.abs(op("log", g, size=G.dim) - G.log(g)).max() <= 1e-12
        Ji = op("jr_inv", x, size=G.dim**2).reshape(G.dim, G.dim)
        assert np.abs(Ji - G.right_jacobian_inv(x)).max() <= 1e-12
        assert np.abs(op("adjoint", g, size=G.dim**2) - G.adjoint(g).ravel()).max() <= 1e-14


# the SE(3) quintic's source (660 kB) takes 10 s of CPU to compile with -Werror: slow
@pytest.mark.parametrize("system", [pytest.param("se3_quintic_tension", marks=pytest.mark.slow),
                                    "se2_quintic_tension"])
def test_generated_group_source_compiles_with_every_warning_an_error(system, tmp_path):
    import _toy_systems as toys

    source = toys.generated_dir() / f"c_{system}.c"
    if not source.is_file():
        pytest.skip(f"generated/c_{system}.c not present (make derive)")
    cmd = [*build.compiler(), *STRICT_CFLAGS, "-c", str(source), "-o", str(tmp_path / "s.o")]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0 and r.stderr == "", f"{' '.join(cmd)}\n{r.stderr}"
