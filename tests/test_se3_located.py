"""The SE(3) closed loops' saturation switches located in C (``kernels/located.h``).

Every test compiles an SE(3) loop's C (minutes of gcc), so the module is slow.

* ``stage_switch``, what the located CF4 evaluates at each step's first stage, is
  the stage map then the six entries of ``M_raw``, bit for bit the C ``outputs``
  and ``rhs`` (the same reduced expressions) and the numpy stage map to 1e-12;
* the C located run against the Python loop (scipy's brentq on the C steps): the
  same switch times and states to 1e-10, on ``se3-docking`` with a small
  ``M_max`` and on the paper's scenario lifted to SE(3), whose switches are also
  the SO(3) run's (the reduction, a route through other generated code);
* with the saturation active the located run stays fourth order: the differences
  of runs at h, h/2, h/4 fall by 2^4;
* ``simulate`` on the C backend takes the C kernel (the Python loop never runs).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from sasaki import scenario as sc
from sasaki import tracking
from sasaki.dynamics import load_system
from sasaki.experiment import plan
from sasaki.tracking import (
    _integrate_located,
    _integrate_located_py,
    initial_state,
    simulate,
    tracking_params,
    tracking_system,
)

pytestmark = pytest.mark.slow

Z = [0.0, 0.0, 0.0]
#: se3-docking's unsaturated |M_raw|_2 is 0.20 at the start and 0.03 at the end:
#: this bound saturates the first seconds
DOCKING_M_MAX = 0.1


def _have_c() -> bool:
    from sasaki.backends import build

    return build.have_compiler()


@pytest.fixture(autouse=True)
def _need_c():
    if not _have_c():
        pytest.skip("no C compiler")


def _docking() -> sc.Scenario:
    return sc.builtin("se3-docking").with_(M_max=DOCKING_M_MAX)


def _lifted() -> sc.Scenario:
    """The paper's scenario on SE(3), as ``tests/test_se3_scenario.py`` lifts it."""
    return sc.PAPER.with_(group="SE3", m=2.5, p0=Z, pT=Z, V0=Z, VT=Z, k_p=3.0, k_v=2.0,
                          offset_position=Z, offset_V=Z, force0=Z)


CASES = {"docking": (_docking, "cubic"), "lifted": (_lifted, "natural_quintic_tension")}


@pytest.fixture(scope="module", params=sorted(CASES))
def case(request):
    """(scenario, nominal, C-bound loop, y0, step, steps, M_raw slice) of one case."""
    make, nominal = CASES[request.param]
    s = make()
    y0 = initial_state(s, nominal, plan(s, nominal, "numpy").y0)
    system = load_system(tracking_system(s, nominal), "c")
    bound = system.bind(**tracking_params(s, nominal))
    return s, nominal, bound, y0, s.T / s.n_steps, s.n_steps, system.output_slices["M_raw"]


def test_stage_switch_is_the_stage_map_and_the_six_entries_of_M_raw(case):
    s, _, bound, y0, h, n, M_raw = case
    lib, ref = bound.system.clib, load_system(bound.system.name, "numpy")
    b_np = ref.bind(**tracking_params(s, case[1]))
    n_stage, vec = ref.module.N_STAGE, list(ref.module.VEC_INDICES)
    n_out = max(sl.stop for sl in bound.system.output_slices.values())
    states = bound.integrate_fixed(y0, 0.0, h, 200)
    assert M_raw.stop - M_raw.start == 6
    sides = set()
    for y in states[::20]:
        y = np.ascontiguousarray(y)
        out, rhs, both = np.empty(n_out), np.empty(len(y)), np.empty(n_stage + 6)
        lib.outputs_p(y.ctypes.data, bound._Pp, out.ctypes.data)
        lib.rhs_p(y.ctypes.data, bound._Pp, rhs.ctypes.data)
        lib.stage_switch_p(y.ctypes.data, bound._Pp, both.ctypes.data)
        np.testing.assert_array_equal(both[n_stage:], out[M_raw])
        np.testing.assert_array_equal(both[n_stage - len(vec): n_stage], rhs[vec])
        g = b_np.stage(y)
        assert np.abs(both[:n_stage] - g).max() <= 1e-12 * max(1.0, np.abs(g).max())
        sides.add(bool(np.linalg.norm(both[n_stage:]) > s.M_max))
    assert sides == {True, False}


def test_c_located_run_is_the_python_loop(case):
    s, _, bound, y0, h, n, M_raw = case
    states, events = _integrate_located(bound, y0, h, n, s.M_max, M_raw)
    ref, ref_events = _integrate_located_py(bound, y0, h, n, s.M_max, M_raw)
    assert len(events) >= 1 and len(events) == len(ref_events)
    assert np.abs(np.subtract(events, ref_events)).max() < 1e-10
    scale = np.maximum(1.0, np.abs(ref).max(axis=0))
    assert (np.abs(states - ref) / scale).max() < 1e-10
    # each located switch is on the sphere |M_raw|_2 = M_max, between the grid's sides
    m = np.linalg.norm(bound.outputs(states)[:, M_raw], axis=1)
    for t in events:
        k = int(t / h)
        assert (m[k] - s.M_max) * (m[k + 1] - s.M_max) <= 0.0


def test_lifted_switches_are_the_so3_runs():
    """The lifted paper scenario's C-located switches are the SO(3) paper run's."""
    se3, nominal = _lifted(), "natural_quintic_tension"
    r3 = simulate(sc.PAPER, nominal, plan(sc.PAPER, nominal, "c").y0, "c")
    r6 = simulate(se3, nominal, plan(se3, nominal, "numpy").y0, "c")
    assert r3.switches and len(r6.switches) == len(r3.switches)
    assert np.abs(np.subtract(r6.switches, r3.switches)).max() < 1e-9
    for k in ("u_L2", "M_L2"):
        assert np.abs(r6.norms[k] - r3.norms[k]).max() < 1e-9


def test_located_run_stays_fourth_order_with_the_saturation_active(case):
    """Runs at 2^-j of a coarse step (the case's own switches all kept): the
    differences of successive runs at the common end fall by 2^4 per halving."""
    s, _, bound, y0, _, _, M_raw = case
    n0 = 150
    ends, counts = [], []
    for j in range(3):
        n = n0 * 2**j
        states, events = _integrate_located(bound, y0, s.T / n, n, s.M_max, M_raw)
        ends.append(states[-1])
        counts.append(len(events))
    assert counts[0] >= 1 and len(set(counts)) == 1, counts
    d1, d2 = (float(np.abs(ends[j] - ends[j + 1]).max()) for j in (0, 1))
    order = math.log2(d1 / d2)
    assert 3.5 < order < 4.6, (d1, d2, order)


def test_simulate_on_c_runs_the_c_kernel(case, monkeypatch):
    s, nominal, *_ = case

    def no_python_loop(*args, **kwargs):
        raise AssertionError("the Python loop ran on the C backend")

    monkeypatch.setattr(tracking, "_integrate_located_py", no_python_loop)
    r = simulate(s, nominal, plan(s, nominal, "numpy").y0, "c")
    assert r.switches and r.error_estimate < 1e-8
