"""An SE(3) loop tracks the planned nominal: its jets reset to the boundary solution.

The natural quintic in tension's jet equations grow like ``e^(eps2 t)``: integrated
forward from its start alone, the nominal inside the closed loop leaves the planned
curve by the rounding error times ``e^(eps2 T)``.  ``sasaki.tracking.curve_resets``
puts knots every e-folding, where ``_integrate_knots`` resets the nominal to the
solution's own states.  The second route is the boundary solution itself: the
loop's nominal part must be the curve ``sol(t)`` at every sample.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from sasaki.errors import AccuracyError
from sasaki.experiment import plan, track
from sasaki.layouts import slices
from sasaki.sweep import studies
from sasaki.sweep.spec import apply_point, loads_spec
from sasaki.tracking import curve_resets, simulate

Q = "natural_quintic_tension"


@pytest.fixture(scope="module")
def long_tension():
    """A point of the ``se3-claim`` study with eps2 T = 29 (T = 10.4 s, eps2 = 2.82)."""
    spec = loads_spec(studies.BUILTIN["se3-claim"].replace("count = 2048", "count = 16"))
    s = apply_point(spec.base, spec.points[7])
    assert s.eps2 * s.T > 25
    return s


def test_the_knots_are_one_e_folding_apart_on_the_step_grid(long_tension):
    s = long_tension
    curve = lambda t: np.zeros((len(np.atleast_1d(t)), 46))  # noqa: E731
    knots, starts = curve_resets(s, Q, curve)
    assert len(knots) == math.ceil(s.eps2 * s.T) + 1 and len(starts) == len(knots) - 1
    assert knots[0] == 0.0 and knots[-1] == s.T
    h = s.T / s.n_steps
    assert np.allclose(knots / h, np.round(knots / h), atol=1e-9)
    assert np.diff(knots).max() <= 1.0 / s.eps2 + h
    assert len(curve_resets(s, "cubic", curve)[0]) == 2  # no interior knot


@pytest.mark.slow
def test_the_loop_tracks_the_planned_quintic_at_a_long_tension_horizon(long_tension):
    s = long_tension
    sol = plan(s, Q, "c", time_limit=None)
    with pytest.raises(AccuracyError):  # the nominal integrated from its start alone
        simulate(s, Q, sol.y0, "c")
    res = track(s, Q, sol, "c")
    assert res.error_estimate <= 1e-6
    sl, nom = slices("se3_tracking_quintic_tension"), slices(sol.system_name)
    Y = sol(res.t)
    for f in ("W0", "W1", "W4"):
        assert np.abs(res.states[:, sl[f]] - Y[:, nom[f]]).max() <= 1e-8 * max(
            1.0, np.abs(Y[:, nom[f]]).max()), f
    assert np.abs(res.states[:, sl["gd"]] - Y[:, nom["g"]]).max() <= 1e-9
