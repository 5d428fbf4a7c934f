"""The generated closed loops on SE(3) (``se3_tracking_cubic``, ``se3_tracking_quintic_tension``,
``se3_tracking_min_command``).

Independent routes:
* the generated numpy and C code against a plain-float evaluation of the
  sympy expressions of :mod:`sasaki.derive.lie.tracking` (pydy style), and the
  exact Jacobian against central differences, with a true plant unlike the model;
* ``w_d_dot`` against central differences of ``w_d`` along the loop's own flow;
* zero tracking error at t = 0: the plant flies the nominal and ``M`` is
  :func:`sasaki.command.command`'s feed-forward;
* an offset start: the configuration and velocity errors decay;
* the reduction: with ``I = diag(J, m I3)`` and no translation, the SE(3) loop's
  rotation, ``Omega``, ``tau``, ``M`` and ``L2`` are the SO(3) loop's on the
  paper's scenario.
"""
from __future__ import annotations

import numpy as np
import pytest
from _se3_loop import _metric, _params, _random_state

from sasaki import so3
from sasaki.command import command, wrench
from sasaki.dynamics import load_system
from sasaki.group import SE3
from sasaki.layouts import GROUP_NOMINAL_OF, GROUP_TRACKING_SYSTEMS, slices

G = SE3()


def _have_c() -> bool:
    from sasaki.backends import build

    return build.have_compiler()


def _start(name: str, rng: np.random.Generator, I: np.ndarray, offset=None,  # noqa: E741
           scale: float = 0.3, jets: int = 6) -> np.ndarray:
    """A closed-loop start on a random nominal jet (``W0 .. W_{jets - 1}``, the
    others zero): with zero tracking error (``g = g_d``, ``xi = W0``, ``w = I W1``),
    or ``offset = (pose twist, twist)``."""
    sl = slices(name)
    y = np.zeros(sum(s.stop - s.start for s in sl.values()))
    gd = G.exp(rng.normal(size=6))
    y[sl["gd"]] = gd.ravel()
    for f in [f for f in sl if f.startswith("W")][:jets]:
        y[sl[f]] = scale * rng.normal(size=6)
    y[sl["g"]], y[sl["xi"]], y[sl["w"]] = gd.ravel(), y[sl["W0"]], wrench(I, y[sl["W1"]])
    if offset is not None:
        y[sl["g"]] = (gd @ G.exp(offset[0])).ravel()
        y[sl["xi"]] = y[sl["W0"]] + offset[1]
    return y


@pytest.fixture(scope="module", params=GROUP_TRACKING_SYSTEMS)
def reference(request):
    from sasaki.derive.first_order import numeric
    from sasaki.derive.lie.min_command import group_min_command_system
    from sasaki.derive.lie.systems import group_system
    from sasaki.derive.lie.tracking import se3_tracking_system

    nominal = GROUP_NOMINAL_OF[request.param]
    built = (group_min_command_system("SE3") if nominal == "se3_min_command"
             else group_system(nominal))
    sysm = se3_tracking_system(request.param, built)
    outs = [e for _, v in sysm.extra["outputs"] for e in v]
    return request.param, numeric(sysm, list(sysm.rhs)), numeric(sysm, outs)


@pytest.mark.xdist_group("derive")
@pytest.mark.parametrize("backend", ["numpy", pytest.param("c", marks=pytest.mark.slow)])
def test_generated_matches_symbolic(reference, backend):
    name, f_rhs, f_out = reference
    if backend == "c" and not _have_c():
        pytest.skip("no C compiler")
    rng = np.random.default_rng(11)
    b_all = load_system(name, backend)
    saturated = 0
    for M_max in (1e100, 2.0):
        p = _params(name, _metric(rng), M_max, plant=rng)
        b = b_all.bind(**p)
        for _ in range(4):
            y = _random_state(name, rng)
            got_rhs, got_out = b.rhs(y), b.outputs(y)
            for got, ref in ((got_rhs, f_rhs(y, p)), (got_out, f_out(y, p))):
                ref = np.array(ref)
                assert np.abs(got - ref).max() <= 1e-11 * np.abs(ref).max()
            saturated += np.linalg.norm(got_out[b_all.output_slices["M_raw"]]) > M_max
    assert saturated >= 2  # both branches of the saturation were exercised


@pytest.mark.parametrize("name", GROUP_TRACKING_SYSTEMS)
def test_jacobian_matches_differences(name):
    rng = np.random.default_rng(5)
    b = load_system(name, "numpy").bind(**_params(name, _metric(rng), plant=rng))
    y = _random_state(name, rng)
    Jac, d = b.jacobian(y), 1e-6
    fd = np.empty_like(Jac)
    for i in range(len(y)):
        e = np.zeros(len(y))
        e[i] = d
        fd[:, i] = (b.rhs(y + e) - b.rhs(y - e)) / (2 * d)
    assert np.abs(fd - Jac).max() < 1e-7 * np.abs(Jac).max()


@pytest.mark.parametrize("name", GROUP_TRACKING_SYSTEMS)
def test_w_d_dot_is_the_derivative_along_the_flow(name):
    rng = np.random.default_rng(2)
    I = _metric(rng)  # noqa: E741
    s = load_system(name, "numpy")
    p = _params(name, I)
    y0 = _start(name, rng, I, offset=(0.4 * rng.normal(size=6), 0.3 * rng.normal(size=6)))
    wd, wdd = s.output_slices["w_d"], s.output_slices["w_d_dot"]
    errs = []
    for h in (1e-3, 5e-4):
        Y = s.integrate_fixed(y0, 0.0, h / 8, 16, "rk8", **p)  # t = -h .. h around t = h
        out = s.outputs(Y[[0, 8, 16]], **p)
        fd = (out[2, wd] - out[0, wd]) / (2 * h)
        errs.append(np.abs(fd - out[1, wdd]).max() / np.abs(out[1, wdd]).max())
    # central differences: second order, the error falls ~4x when h halves
    assert errs[1] < 5e-4 and 3.0 < errs[0] / errs[1] < 5.0, errs


@pytest.mark.parametrize("name", GROUP_TRACKING_SYSTEMS)
def test_zero_error_start_flies_the_nominal_with_the_feed_forward(name):
    rng = np.random.default_rng(4)
    I = _metric(rng)  # noqa: E741
    s = load_system(name, "numpy")
    p = _params(name, I)
    sl = slices(name)
    Y = s.integrate_fixed(_start(name, rng, I), 0.0, 1e-3, 1000, "cf4", **p)
    assert np.abs(Y[:, sl["g"]] - Y[:, sl["gd"]]).max() < 1e-10
    assert np.abs(Y[:, sl["xi"]] - Y[:, sl["W0"]]).max() < 1e-10
    out = s.outputs(Y[::100], **p)
    ff = command(I, p["C"], p["K"], *(Y[::100, sl[f"W{k}"]] for k in range(3)), group=G)
    M = out[:, s.output_slices["M"]]
    assert np.abs(M - ff).max() < 1e-9 * np.abs(ff).max()
    assert np.abs(out[:, s.output_slices["eg"]]).max() < 1e-10


@pytest.mark.parametrize("name", GROUP_TRACKING_SYSTEMS)
def test_errors_decay_from_an_offset_start(name):
    rng = np.random.default_rng(6)
    I = _metric(rng)  # noqa: E741
    s = load_system(name, "numpy")
    p = _params(name, I)
    offset = (np.array([0.5, -0.4, 0.3, 0.8, -0.6, 0.5]), np.array([0.3, 0.2, -0.3, 0.4, 0.1, 0.2]))
    # on a geodesic nominal (W1 = W2 = ... = 0 at the start: its speed stays bounded)
    Y = s.integrate_fixed(_start(name, rng, I, offset, jets=1), 0.0, 2e-3, 4000, "cf4", **p)
    out = s.outputs(Y[::500], **p)
    eg = np.linalg.norm(out[:, s.output_slices["eg"]], axis=1)
    exi = np.linalg.norm(out[:, s.output_slices["exi"]], axis=1)
    assert eg[0] > 0.5 and exi[0] > 0.3
    assert eg[-1] < 5e-2 * eg[0] and exi[-1] < 5e-2 * exi[0], (eg, exi)
    # the rotation and the position each converge, not only their sum
    sl = slices(name)
    g, gd = Y[-1, sl["g"]].reshape(4, 4), Y[-1, sl["gd"]].reshape(4, 4)
    assert so3.distance(g[:3, :3], gd[:3, :3]) < 5e-2
    assert np.linalg.norm(g[:3, 3] - gd[:3, 3]) < 5e-2


def _lift(so3_state: np.ndarray, so3_name: str, name: str) -> np.ndarray:
    """The SE(3) closed-loop state of an SO(3) one: no translation, zero forces."""
    a, b = slices(so3_name), slices(name)
    y = np.zeros(sum(s.stop - s.start for s in b.values()))
    for so3_f, f in (("R", "g"), ("Rd", "gd")):
        g = np.eye(4)
        g[:3, :3] = so3_state[a[so3_f]].reshape(3, 3)
        y[b[f]] = g.ravel()
    for so3_f, f in (("Omega", "xi"), ("tau", "w"), *((k, k) for k in b if k.startswith("W"))):
        y[b[f].start: b[f].start + 3] = so3_state[a[so3_f]]
    y[b["L2"]] = so3_state[a["L2"]]
    return y


@pytest.mark.parametrize("nominal, name", [("cubic", "se3_tracking_cubic"),
                                           ("natural_quintic_tension",
                                            "se3_tracking_quintic_tension"),
                                           ("min_command", "se3_tracking_min_command")])
def test_without_translation_the_loop_is_the_so3_loop(nominal, name):
    from sasaki.experiment import plan
    from sasaki.scenario import PAPER
    from sasaki.tracking import initial_state, tracking_params, tracking_system

    so3_name = tracking_system(PAPER, nominal)
    y0 = initial_state(PAPER, nominal, plan(PAPER, nominal).y0)
    p3 = tracking_params(PAPER, nominal)
    I = np.zeros((6, 6))  # noqa: E741
    I[:3, :3], I[3:, 3:] = PAPER.J, 2.5 * np.eye(3)
    p6 = {**{k: v for k, v in p3.items() if k != "J"}, "I": I, "Iinv": np.linalg.inv(I),
          "k_p": 3.0, "k_v": 2.0}
    h, n = PAPER.T / PAPER.n_steps, PAPER.n_steps
    s3, s6 = load_system(so3_name), load_system(name, "numpy")
    Y3 = s3.integrate_fixed(y0, 0.0, h, n, "cf4", **p3)
    Y6 = s6.integrate_fixed(_lift(y0, so3_name, name), 0.0, h, n, "cf4", **p6)
    lifted = np.array([_lift(y, so3_name, name) for y in Y3[::50]])
    assert np.abs(Y6[::50] - lifted).max() < 1e-9
    o3, o6 = s3.outputs(Y3[::50], **p3), s6.outputs(Y6[::50], **p6)
    M3, M6 = o3[:, s3.output_slices["M"]], o6[:, s6.output_slices["M"]]
    assert np.abs(M6[:, :3] - M3).max() < 1e-9 and np.abs(M6[:, 3:]).max() < 1e-12
    u3, u6 = o3[:, s3.output_slices["u"]], o6[:, s6.output_slices["u"]]
    assert np.abs(u6[:, :3] - u3).max() < 1e-9 * max(1.0, np.abs(u3).max())
    # the saturation of the paper's scenario was active: both branches are compared
    assert (np.linalg.norm(o3[:, s3.output_slices["M_raw"]], axis=1) > PAPER.M_max).any()


def _stage_columns(name: str, y: np.ndarray) -> list:
    """Each trivialised coordinate of the stage Jacobian as ``(where, c)``: a state
    entry (``c = None``) or the direction ``g exp(t E_c)`` of a group field."""
    cols = []
    for f, s in slices(name).items():
        if f in ("g", "gd"):
            cols.extend((s, c) for c in range(6))
        else:
            cols.extend((i, None) for i in range(s.start, s.stop))
    return cols


@pytest.mark.parametrize("name", GROUP_TRACKING_SYSTEMS)
def test_stage_jacobian_matches_differences(name):
    """The trivialised stage Jacobian (its ``g`` and ``g_d`` columns along
    ``g exp(t E_c)``, the stage reading both through ``g^-1 g_d``): numpy's
    against central differences."""
    rng = np.random.default_rng(9)
    p = _params(name, _metric(rng), plant=rng)
    y = _random_state(name, rng)
    b = load_system(name, "numpy").bind(**p)
    cols = _stage_columns(name, y)

    def moved(col, t):
        z = y.copy()
        where, c = col
        if c is None:
            z[where] += t
        else:
            z[where] = (y[where].reshape(4, 4) @ G.exp(t * np.eye(6)[c])).ravel()
        return z

    SJ, d = b.stage_jacobian(y), 1e-6
    assert SJ.shape[1] == len(cols)
    fd = np.column_stack([(b.stage(moved(col, d)) - b.stage(moved(col, -d))) / (2 * d)
                          for col in cols])
    assert np.abs(fd - SJ).max() < 1e-7 * np.abs(SJ).max()


@pytest.mark.slow
@pytest.mark.parametrize("name", GROUP_TRACKING_SYSTEMS)
def test_stage_jacobian_c_matches_numpy(name):
    """The C ``stage_jac``, a gather from ``jac`` (its group columns from ``jac``'s
    entries), against numpy's (slow: the loop's C takes minutes of gcc)."""
    if not _have_c():
        pytest.skip("no C compiler")
    rng = np.random.default_rng(9)
    p = _params(name, _metric(rng), plant=rng)
    y = _random_state(name, rng)
    SJ = load_system(name, "numpy").bind(**p).stage_jacobian(y)
    got = load_system(name, "c").bind(**p).stage_jacobian(y)
    assert np.abs(got - SJ).max() <= 1e-12 * np.abs(SJ).max()
