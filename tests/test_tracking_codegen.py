"""Generated tracking systems against the symbolic derivation (pydy-style).

The generated numpy and C closed loops (rhs and derived outputs) must agree
with a plain-float evaluation of the sympy expressions of
:mod:`sasaki.derive.tracking` (:func:`sasaki.derive.first_order.numeric`, which
evaluates the intermediates one at a time and shares no code with the
printers), at random states, for the paper's inertia and a random SPD one,
with the saturation both active and inactive.  The exact Jacobian is checked
against central differences of the generated rhs.
"""
from __future__ import annotations

import numpy as np
import pytest

from sasaki import so3
from sasaki.dynamics import load_system
from sasaki.layouts import LAYOUTS, PARAMS, TRACKING_SYSTEMS, slices
from sasaki.scenario import PAPER

pytest.importorskip("sympy")


@pytest.fixture(scope="module", params=TRACKING_SYSTEMS)
def reference(request):
    from sasaki.derive.first_order import numeric
    from sasaki.derive.pipeline import first_order_system

    sysm = first_order_system(request.param)
    outs = [e for _, v in sysm.extra["outputs"] for e in v]
    return request.param, numeric(sysm, list(sysm.rhs)), numeric(sysm, outs)


def _state(name, rng):
    y = np.zeros(sum(n for _, n in LAYOUTS[name]))
    for s in slices(name).values():
        if s.stop - s.start == 9:
            y[s] = so3.exp(rng.normal(size=3) * 1.2).ravel()
        else:
            y[s] = rng.normal(size=s.stop - s.start)
    return y


def _params(name, rng, J, M_max):
    p = {"J": J, "Jinv": np.linalg.inv(J)}
    for k, sh in PARAMS[name]:
        if sh == ():
            p[k] = float(rng.uniform(0.3, 2.5))
    p["M_max"] = M_max
    return p


@pytest.mark.parametrize("backend", ["numpy", "c"])
def test_generated_matches_symbolic(reference, backend, rng):
    name, f_rhs, f_out = reference
    if backend == "c":
        from sasaki.backends import build

        if not build.have_compiler():
            pytest.skip("no C compiler")
    s = load_system(name, backend)
    A = rng.normal(size=(3, 3))
    saturated = 0
    for J in (PAPER.J, A @ A.T + 0.3 * np.eye(3)):
        for M_max in (1e100, 0.5):
            p = _params(name, rng, J, M_max)
            b = s.bind(**p)
            for _ in range(5):
                y = _state(name, rng)
                ref_rhs = np.array(f_rhs(y, p))
                ref_out = np.array(f_out(y, p))
                got_rhs, got_out = b.rhs(y), b.outputs(y)
                for got, ref, what in ((got_rhs, ref_rhs, "rhs"), (got_out, ref_out, "outputs")):
                    err = np.abs(got - ref).max() / np.abs(ref).max()
                    assert err < 1e-11, (what, err)
                Mr = got_out[s.output_slices["M_raw"]]
                saturated += np.linalg.norm(Mr) > M_max
    assert saturated >= 5  # both branches of the saturation were exercised


def test_jacobian_matches_differences(rng):
    for name in TRACKING_SYSTEMS:
        s = load_system(name)
        J = PAPER.J
        b = s.bind(**_params(name, rng, J, 1e100))
        for _ in range(3):
            y = _state(name, rng)
            Jac = b.jacobian(y)
            d = 1e-6
            fd = np.empty_like(Jac)
            for i in range(len(y)):
                e = np.zeros(len(y))
                e[i] = d
                fd[:, i] = (b.rhs(y + e) - b.rhs(y - e)) / (2 * d)
            err = np.abs(fd - Jac).max() / np.abs(Jac).max()
            assert err < 1e-7, (name, err)


def test_stage_switch_is_the_stage_map_and_M_raw_bit_for_bit(rng):
    """``stage_switch`` (what the located CF4 evaluates at each step's first stage,
    ``kernels/located.h``) is the stage map followed by ``M_raw``: its ``M_raw``
    and its vector rates equal the C ``outputs`` and ``rhs`` entry points to the
    last bit (the same reduced expressions of the one CSE pass, printed in other
    functions), on both sides of the saturation, so the switch function g is
    unchanged by reading it off the stage; the whole stage map agrees with the
    numpy printer's.  (C's ``stage`` is a copy of its first entries.)"""
    from sasaki.backends import build

    if not build.have_compiler():
        pytest.skip("no C compiler")
    for name in TRACKING_SYSTEMS:
        s, ref = load_system(name, "c"), load_system(name, "numpy")
        lib, M_raw = s.clib, s.output_slices["M_raw"]
        n_out = max(sl.stop for sl in s.output_slices.values())
        vec, n_stage = list(ref.module.VEC_INDICES), ref.module.N_STAGE
        sides = set()
        for M_max in (1e100, 0.5):
            p = _params(name, rng, PAPER.J, M_max)
            b, b_np = s.bind(**p), ref.bind(**p)
            for _ in range(4):
                y = _state(name, rng)
                out, rhs = np.empty(n_out), np.empty(len(y))
                lib.outputs_p(y.ctypes.data, b._Pp, out.ctypes.data)
                lib.rhs_p(y.ctypes.data, b._Pp, rhs.ctypes.data)
                both = np.empty(n_stage + 3)
                lib.stage_switch_p(y.ctypes.data, b._Pp, both.ctypes.data)
                np.testing.assert_array_equal(both[n_stage:], out[M_raw])
                np.testing.assert_array_equal(both[n_stage - len(vec) : n_stage], rhs[vec])
                g = b_np.stage(y)
                assert np.abs(both[:n_stage] - g).max() <= 1e-12 * max(1.0, np.abs(g).max())
                sides.add(bool(np.linalg.norm(both[n_stage:]) > M_max))
        assert sides == {True, False}, name
