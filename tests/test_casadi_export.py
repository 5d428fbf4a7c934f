"""The CasADi export of the generated systems and the SO(3) transcription as a user's tool."""
from __future__ import annotations

import zlib

import numpy as np
import pytest

from sasaki import load_system, so3
from sasaki.errors import InputError
from sasaki.group import group_of
from sasaki.layouts import LAYOUTS, PARAMS, SYSTEM_NAMES
from sasaki.ocp import casadi_dynamics
from sasaki.ocp import collocation as col

ca = pytest.importorskip("casadi")


def _spd(rng: np.random.Generator, d: int = 3) -> np.ndarray:
    A = rng.normal(size=(d, d))
    return A @ A.T + np.eye(d)


def _params(name: str, rng: np.random.Generator, M_max: float) -> dict:
    """Valid parameters of ``name``: an SPD ``J`` (the metric ``I`` on another group), the
    plant's ``Jp`` (SE(3): ``Ip``, 6 x 6) with its inverse, the other scalars in [0.2, 2]
    (``M_max`` as given)."""
    metric, shape = PARAMS[name][0]
    out: dict = {metric: _spd(rng, shape[0])}
    plants = {"Jp": _spd(rng), "Ip": _spd(rng, 6)}
    plants.update({f"{k}inv": np.linalg.inv(v) for k, v in list(plants.items())})
    for k, shape in PARAMS[name]:
        if shape or k in out:  # the metric's inverse is optional
            continue
        if k.split("_")[0] in plants:
            out[k] = float(plants[k.split("_")[0]][int(k[-2]), int(k[-1])])
        else:
            out[k] = M_max if k == "M_max" else float(rng.uniform(0.2, 2.0))
    return out


def _states(name: str, rng: np.random.Generator, n: int) -> np.ndarray:
    """``n`` states of ``name``: rotations (group elements) from random vectors, the rest
    of every size from 1e-2 to 10 (so the closed loops' commands saturate at some and not
    at others)."""
    rows = []
    group = group_of(name)
    for _ in range(n):
        scale = 10.0 ** rng.uniform(-2.0, 1.0)
        parts = [group.exp(rng.normal(size=group.dim) * 2.0).ravel() if field == "g"
                 else so3.exp(rng.normal(size=3) * 2.0).ravel() if field == "R" or size == 9
                 else scale * rng.normal(size=size) for field, size in LAYOUTS[name]]
        rows.append(np.concatenate(parts))
    return np.array(rows)


@pytest.mark.parametrize("M_max", [0.05, 50.0])
@pytest.mark.parametrize("name", SYSTEM_NAMES)
def test_casadi_dynamics_matches_the_numpy_rhs(name, M_max):
    if M_max != 0.05 and not any(k == "M_max" for k, _ in PARAMS[name]):
        pytest.skip("no saturation in this system: one M_max is enough")
    rng = np.random.default_rng(zlib.crc32(f"{name} {M_max}".encode()))
    params = _params(name, rng, M_max)
    f = casadi_dynamics(name, **params)
    ref_system = load_system(name, backend="numpy")
    Y = _states(name, rng, 40)
    ref = ref_system.rhs(Y, **params)
    got = np.asarray(f.map(len(Y))(Y.T)).T
    assert got.shape == ref.shape == Y.shape
    scale = np.maximum(1.0, np.abs(ref).max(axis=1, keepdims=True))
    assert np.all(np.abs(got - ref) <= 1e-12 * scale), np.abs(got - ref).max()


def test_casadi_dynamics_sees_both_sides_of_the_saturation():
    """The closed loop's select is traced as a condition, not frozen at one branch:
    the same state with a small and a large ``M_max`` gives different torque rates."""
    rng = np.random.default_rng(7)
    name = "tracking_cubic"
    y = _states(name, rng, 1)[0]
    lo, hi = _params(name, np.random.default_rng(1), 1e-3), _params(name, np.random.default_rng(1),
                                                                      1e3)
    a = np.asarray(casadi_dynamics(name, **lo)(y)).ravel()
    b = np.asarray(casadi_dynamics(name, **hi)(y)).ravel()
    for p, got in ((lo, a), (hi, b)):
        assert np.allclose(got, load_system(name, backend="numpy").rhs(y, **p), rtol=1e-12,
                           atol=1e-12)
    assert not np.allclose(a, b)


def test_casadi_dynamics_refuses_an_unknown_system():
    with pytest.raises(InputError, match="unknown system 'cubik'"):
        casadi_dynamics("cubik", J=np.eye(3))


def test_casadi_charts_use_the_so3_series():
    """The collocation's CasADi quaternion exponential and inverse Jacobian are so3's
    (one set of series coefficients), on both sides of their series switches."""
    th = ca.SX.sym("th", 3)
    om = ca.SX.sym("om", 3)
    qexp = ca.Function("q", [th], [col.sx_quat_exp(ca, th)])
    jri = ca.Function("j", [th, om], [col.sx_jr_inv_apply(ca, th, om)])
    rng = np.random.default_rng(3)
    for t in (1e-7, 0.3, 1.9, 2.1, 3.0):
        x = t * so3.exp(rng.normal(size=3))[0]
        w = rng.normal(size=3)
        q = np.asarray(qexp(x)).ravel()
        assert np.allclose(so3.quaternion_matrix(q), so3.exp(x), rtol=0, atol=1e-15)
        assert np.allclose(np.asarray(jri(x, w)).ravel(), so3.right_jacobian_inv(x) @ w,
                           rtol=1e-14, atol=1e-15)
