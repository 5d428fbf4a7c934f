"""Property-based fuzzing of the public runtime API with hypothesis.

Every generated input, malformed or extreme, must end in a result that passes
its own checks (finite where the input was finite and moderate, the right
shape, rotations orthogonal) or in a *named* error: ``ValueError`` (or its
subclass ``ScenarioError``) whose message names the bad argument.  Never a
crash, a hang, or an exception from inside numpy.

The default suite runs a few hundred examples in total; ``make test-slow``
runs the same properties with thousands (profile ``thorough``).
"""
from __future__ import annotations

import math
import os

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from sasaki import scenario as S  # noqa: E402
from sasaki.errors import ScenarioError  # noqa: E402
from sasaki.scenario import PAPER  # noqa: E402

settings.register_profile(
    "default", max_examples=60, deadline=None, derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.register_profile(
    "thorough", max_examples=1500, deadline=None, derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile(os.environ.get("SASAKI_FUZZ_PROFILE", "default"))

#: Floats a hostile user types: ordinary, huge, tiny, signed zeros, nan, inf.
WILD = st.one_of(
    st.floats(-10.0, 10.0),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 1e-300, 1e300, -1e300]),
)
#: Anything that is not a number.
JUNK = st.one_of(st.none(), st.text(max_size=5), st.lists(st.integers(), max_size=4),
                 st.booleans(), st.dictionaries(st.text(max_size=2), st.integers(), max_size=2))


def _named(err: Exception, *names: str) -> bool:
    text = str(err)
    return any(n in text for n in names)


@pytest.fixture(scope="module")
def cubic():
    from sasaki.dynamics import load_system

    return load_system("cubic_tension")


def _state(system, R_entries, v):
    y = np.empty(system.n)
    y[:9] = R_entries
    y[9:] = np.resize(np.asarray(v, dtype=float), system.n - 9)
    return y


@given(R=st.lists(WILD, min_size=9, max_size=9), v=st.lists(WILD, min_size=1, max_size=9),
       eps=st.one_of(WILD, JUNK))
def test_rhs_and_jacobian_of_any_state(cubic, R, v, eps):
    y = _state(cubic, R, v)
    try:
        f = cubic.rhs(y, J=PAPER.J, eps=eps)
        jac = cubic.jacobian(y, J=PAPER.J, eps=eps)
    except ValueError as e:
        assert _named(e, "eps", "y", "R", "rotation", "state"), e
        return
    assert f.shape == (cubic.n,) and jac.shape == (cubic.n, cubic.n)
    if np.all(np.abs(y) < 1e3) and abs(float(eps)) < 1e3:
        assert np.all(np.isfinite(f)) and np.all(np.isfinite(jac))


@given(J=st.lists(WILD, min_size=9, max_size=9) | JUNK)
def test_any_inertia(cubic, J):
    y = _state(cubic, np.eye(3).ravel(), [0.1, 0.2, 0.3])
    try:
        J3 = [J[0:3], J[3:6], J[6:9]] if isinstance(J, list) and len(J) == 9 else J
        f = cubic.rhs(y, J=J3, eps=0.1)
    except ValueError as e:
        assert _named(e, "J"), e
        return
    ev = np.linalg.eigvalsh(np.asarray(J3, dtype=float))
    if 1e-6 < ev[0] and ev[-1] < 1e6:  # a valid J of absurd scale may overflow: IEEE's answer
        assert np.all(np.isfinite(f))


@given(t0=WILD, h=WILD, n=st.one_of(st.integers(-3, 40), st.floats(-3, 40), JUNK),
       v=st.lists(st.floats(-2, 2), min_size=3, max_size=3))
def test_integrate_fixed_with_any_step(cubic, t0, h, n, v):
    y0 = _state(cubic, np.eye(3).ravel(), v)
    try:
        Y = cubic.integrate_fixed(y0, t0, h, n, J=PAPER.J, eps=0.5)
    except ValueError as e:
        assert _named(e, "t0", "h", "n_steps"), e
        return
    assert Y.shape == (int(n) + 1, cubic.n)
    if abs(h) * int(n) <= 1.0:  # moderate horizons stay finite and on SO(3)
        assert np.all(np.isfinite(Y))
        R = Y[-1, :9].reshape(3, 3)
        assert np.abs(R.T @ R - np.eye(3)).max() < 1e-9


@given(T=WILD, n=st.one_of(st.none(), st.integers(-2, 30), st.floats(-2, 30)),
       rtol=st.one_of(st.none(), WILD))
@settings(max_examples=30)
def test_integrate_with_any_horizon(T, n, rtol):
    import sasaki

    y0 = np.concatenate([np.eye(3).ravel(), [0.3, -0.2, 0.1, 0, 0, 0, 0, 0, 0]])
    if n is None and (rtol is None or not (1e-12 <= abs(rtol) <= 1e-2)) or abs(T) > 50:
        return  # an adaptive run at an absurd tolerance or horizon is merely slow
    try:
        tr = sasaki.integrate("cubic_tension", y0, T, n_steps=n, rtol=rtol, J=PAPER.J, eps=0.2)
    except ValueError as e:
        assert _named(e, "T", "n_steps", "rtol"), e
        return
    assert np.all(np.isfinite(tr.states))


#: (table, key) of every scenario field, for the parser fuzz.
FIELDS = [(t, k) for t, keys in S.SCHEMA.items() for k in keys]


@given(field=st.sampled_from(FIELDS),
       value=st.one_of(WILD, JUNK, st.lists(WILD, max_size=10),
                       st.lists(st.lists(WILD, max_size=4), max_size=4), st.integers()))
def test_scenario_parser_with_any_field_value(field, value):
    doc = PAPER.to_dict()
    table, key = field
    doc.setdefault(table, {})[key] = value
    try:
        sc = S._from_tables(doc, "fuzz.toml")
    except ScenarioError as e:
        assert f"{table}.{key}" in str(e) or "fuzz.toml" in str(e), e
        return
    assert math.isfinite(sc.T) and sc.T > 0
    assert np.all(np.isfinite(sc.J))


@given(text=st.text(max_size=200))
def test_scenario_parser_with_any_text(text):
    try:
        S.loads(text, "fuzz.toml")
    except ScenarioError as e:
        assert "fuzz.toml" in str(e), e


@given(argv=st.lists(st.sampled_from(
    ["paper", "simulate", "plan", "build", "scenario", "show", "check", "derive", "--out",
     "--backend", "gpu", "numpy", "--scenario", "--nominal", "cubic", "--quiet", "-x", ""]),
    max_size=5))
@settings(suppress_health_check=[HealthCheck.function_scoped_fixture])
def test_cli_parser_with_any_arguments(argv, capsys):
    from sasaki.cli import build_parser

    try:
        build_parser().parse_known_args(argv)
    except SystemExit as e:  # argparse's own usage error: exit code 2, one usage line
        assert e.code in (0, 2)


@pytest.mark.slow
def test_thousands_of_examples(repo_root, clean_env):
    """The properties above with the ``thorough`` profile (1,500 examples each)."""
    import subprocess
    import sys

    env = dict(clean_env, SASAKI_FUZZ_PROFILE="thorough")
    proc = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-m", "not slow",
         str(repo_root / "tests" / "test_fuzz.py")],
        cwd=repo_root, env=env, capture_output=True, text=True, timeout=1200,
    )
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-2000:]


@given(problem=st.sampled_from(["cubic", "cubic_tension", "quintic_tension",
                                "natural_quintic_tension"]),
       T=st.one_of(st.floats(0.2, 8.0), WILD), r=st.lists(st.floats(-3.0, 3.0), min_size=3,
                                                          max_size=3),
       w=st.lists(st.one_of(st.floats(-3.0, 3.0), WILD), min_size=6, max_size=6),
       eps=st.one_of(st.floats(0.0, 3.0), WILD),
       J=st.one_of(st.just(None), st.lists(st.floats(0.01, 1.0), min_size=3, max_size=3)))
@settings(max_examples=int(os.environ.get("SASAKI_FUZZ_BVP", 15)))
def test_solve_bvp_with_any_data(problem, T, r, w, eps, J):
    """A solution with |F| <= tol, or a named ValueError, or a BVPConvergenceError
    within the time limit (1 s here): the budget's clock (:class:`_clock.JumpClock`)
    stands still, then passes the limit at its 30th reading; the solve has ended by
    then or ends at the next reading, whatever the machine's speed."""
    from _clock import JumpClock

    import sasaki.bvp.budget as budget
    from sasaki import so3, solve_bvp
    from sasaki.errors import BVPConvergenceError

    J = PAPER.J if J is None else np.diag(J)
    tension = {"cubic": {}, "cubic_tension": {"eps": eps}}.get(
        problem, {"eps1": eps, "eps2": 0.5})
    clock, real = JumpClock(30, 10.0), budget.time
    budget.time = clock  # by hand: hypothesis runs many examples in one test call
    try:
        sol = solve_bvp(problem, T, np.eye(3), so3.exp(np.array(r)), w[:3], w[3:], J=J,
                        time_limit=1.0, **tension)
    except ValueError as e:
        assert _named(e, "T", "Omega0", "OmegaT", "eps", "eps1", "GiB"), e
        return
    except BVPConvergenceError as e:
        assert "\n" not in str(e) and e.stages
        assert clock.reads_after_jump <= 1, clock.reads
        return
    finally:
        budget.time = real
    assert sol.residual_history[-1] <= 1e-10
