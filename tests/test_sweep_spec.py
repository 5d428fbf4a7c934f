"""Sweep specs: their size, lazy points, the order axes act in, and inputs that mean nothing."""
from __future__ import annotations

import itertools
import os
import subprocess
import sys
import textwrap
import warnings
from pathlib import Path

import numpy as np
import pytest

import sasaki
from sasaki import scenario as S

pytest.importorskip("pyarrow")
pytest.importorskip("pandas")

from sasaki import sweep  # noqa: E402
from sasaki.errors import ScenarioError  # noqa: E402
from sasaki.sweep import SpecError  # noqa: E402

REPO = Path(sasaki.__file__).resolve().parents[1]
WAYPOINTS = REPO / "scenarios" / "waypoints.toml"

#: the address space a child that loads a huge spec may use: numpy, scipy and the
#: scenario code fit in it many times over, a materialised 10^7-point sweep does not
CHILD_BYTES = 3 << 30


def _grid(axes: str, sweep_keys: str = "") -> str:
    return f'[sweep]\nbase = "paper"\n{sweep_keys}\n[grid]\n{axes}\n'


def _one_line_error(text: str) -> str:
    with pytest.raises(SpecError) as e:
        sweep.loads_spec(text, "spec.toml")
    msg = str(e.value)
    assert "\n" not in msg and msg.startswith("spec.toml")
    return msg


def _child(code: str, *args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    """``code`` in a new interpreter with at most :data:`CHILD_BYTES` of address space
    (one BLAS thread), so a spec that materialises its points fails fast there."""
    prelude = ("import resource, sys\n"
               f"resource.setrlimit(resource.RLIMIT_AS, ({CHILD_BYTES}, {CHILD_BYTES}))\n")
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    return subprocess.run([sys.executable, "-c", prelude + textwrap.dedent(code), *args],
                          capture_output=True, text=True, timeout=timeout, env=env, cwd=REPO)


# ---------------------------------------------------------------- the size of a sweep
def test_a_billion_point_spec_is_refused_before_any_work(tmp_path):
    spec = tmp_path / "huge.toml"
    spec.write_text(_grid('"actuator.C" = { range = [0.1, 2.0], count = 1000000000 }'))
    out = tmp_path / "out"
    r = _child("from sasaki.cli import main; sys.exit(main(sys.argv[1:]))",
               "sweep", str(spec), "--out", str(out), "--workers", "0", "--quiet")
    assert r.returncode == 2, r.stderr[-2000:]
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "1000000000 points" in lines[0] and "max_points" in lines[0]
    assert str(spec) in lines[0] and "Traceback" not in r.stderr
    assert not out.exists()  # refused before the store was made


@pytest.mark.parametrize("sampling", [
    '[grid]\n"actuator.C" = { range = [0.1, 2.0], count = 11 }\n'
    '"nominal.eps2" = { values = [0.1, 0.5] }',
    '[random]\nmethod = "sobol"\ncount = 22\n[random.axes]\n'
    '"actuator.C" = { range = [0.1, 2.0] }',
])
def test_max_points_in_the_spec_sets_the_limit(sampling):
    text = f'[sweep]\nbase = "paper"\nmax_points = 21\n{sampling}\n'
    msg = _one_line_error(text)
    assert "22 points" in msg and "sweep.max_points = 21" in msg
    assert len(sweep.loads_spec(text.replace("max_points = 21", "max_points = 22")).points) == 22
    assert "sweep.max_points" in _one_line_error(text.replace("21", "0"))


def test_a_latin_hypercube_above_its_limit_is_refused():
    from sasaki.sweep.sampling import MAX_LHS

    msg = _one_line_error(f'[sweep]\nbase = "paper"\n[random]\nmethod = "lhs"\n'
                          f'count = {MAX_LHS + 1}\n[random.axes]\n'
                          '"actuator.C" = { range = [0.1, 2.0] }\n')
    assert "random.count" in msg and "sobol" in msg


def test_a_sobol_sweep_longer_than_scipys_sequence_is_refused():
    from sasaki.sweep.sampling import MAX_SOBOL

    msg = _one_line_error(f'[sweep]\nbase = "paper"\nmax_points = {2 * MAX_SOBOL}\n[random]\n'
                          f'method = "sobol"\ncount = {MAX_SOBOL + 1}\n[random.axes]\n'
                          '"actuator.C" = { range = [0.1, 2.0] }\n')
    assert "random.count" in msg and str(MAX_SOBOL) in msg
    last = sweep.loads_spec(f'[sweep]\nbase = "paper"\nmax_points = {MAX_SOBOL}\n[random]\n'
                            f'method = "sobol"\ncount = {MAX_SOBOL}\n[random.axes]\n'
                            '"actuator.C" = { range = [0.1, 2.0] }\n').points
    assert len(last[-2:]) == 2


@pytest.mark.parametrize("sampling", [
    '[grid]\n"actuator.C" = { range = [0.1, 2.0], count = 10000, spacing = "log" }\n'
    '"nominal.eps2" = { range = [0.1, 3.0], count = 1000 }',
    '[random]\nmethod = "sobol"\ncount = 10000000\nseed = 2\n[random.axes]\n'
    '"actuator.C" = { range = [0.1, 2.0] }\nspeed0 = { range = [0.0, 1.5] }',
    '[random]\nmethod = "uniform"\ncount = 100000000\n[random.axes]\n'
    '"actuator.C" = { range = [0.1, 2.0] }',
])
def test_a_huge_spec_loads_in_bounded_memory(sampling):
    """10^7 and 10^8 points load with a few MB of Python allocations (a list of them
    would be several GB), and their first and last batches are there at once."""
    r = _child("""
        import tracemalloc
        from scipy.stats import qmc  # imported first: a module's own allocations are not a spec's
        from sasaki import sweep
        text = sys.argv[1]
        tracemalloc.start()
        s = sweep.loads_spec(text)
        first, last = s.points.take(0, 64), s.points.take(len(s.points) - 64, len(s.points))
        peak = tracemalloc.get_traced_memory()[1]
        print(len(s.points), len(first), len(last), peak)
        """, f'[sweep]\nbase = "paper"\n{sampling}\n')
    assert r.returncode == 0, r.stderr[-2000:]
    n, a, b, peak = map(int, r.stdout.split())
    assert n >= 10**7 and a == b == 64
    assert peak < 20 << 20, f"{peak / 2**20:.1f} MiB traced while loading {n} points"


def test_a_huge_sweep_runs_in_bounded_memory(tmp_path):
    """A 10^7-point sweep stores its first parts with a few MB of Python allocations: the
    ids still to run and the batches' points are made as the run needs them."""
    spec = ('[sweep]\nbase = "paper"\nnominals = ["cubic"]\nbatch = 16\n[set]\n'
            '"output.samples" = 51\n[grid]\n'
            '"actuator.C" = { range = [0.5, 2.0], count = 10000, spacing = "log" }\n'
            '"nominal.eps2" = { range = [0.1, 3.0], count = 1000 }\n')
    r = _child("""
        import os, signal, threading, time, tracemalloc
        from pathlib import Path
        from sasaki import sweep
        s, out = sweep.loads_spec(sys.argv[1]), Path(sys.argv[2])
        assert len(s.points) == 10**7

        def stop():  # Ctrl-C once three parts are stored
            while len(list(out.glob("parts/part-*.parquet"))) < 3:
                time.sleep(0.01)
            os.kill(os.getpid(), signal.SIGINT)
        # a one-point sweep first: the imports and the systems are not the run's
        sweep.run(sweep.loads_spec(sys.argv[3]), Path(sys.argv[4]), workers=0, progress=False)
        threading.Thread(target=stop, daemon=True).start()
        tracemalloc.start()
        try:
            sweep.run(s, out, workers=0, progress=False)
        except KeyboardInterrupt:
            print(tracemalloc.get_traced_memory()[1])
        """, spec, str(tmp_path / "out"), spec.replace("count = 1000", "count = 1"),
               str(tmp_path / "warm"))
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.strip(), "the sweep ended before it was interrupted"
    assert int(r.stdout) < 20 << 20, f"{int(r.stdout) / 2**20:.1f} MiB traced"


def _materialised_grid(defs: dict) -> list[dict]:
    """The grid as the reference made it: every axis's values, then their product."""
    vals = {a: (d if isinstance(d, list) else
                (np.geomspace if d[3] == "log" else np.linspace)(d[0], d[1], d[2]).tolist())
            for a, d in defs.items()}
    return [dict(zip(vals, c)) for c in itertools.product(*vals.values())]


def _materialised_random(method: str, n: int, seed: int, ranges: dict) -> list[dict]:
    """The samples as the reference made them: all ``n`` unit samples at once."""
    from scipy.stats import qmc

    dim = len(ranges)
    if method == "uniform":
        u = np.random.default_rng(seed).random((n, dim))
    elif method == "lhs":
        u = qmc.LatinHypercube(d=dim, seed=seed).random(n)
    else:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            u = qmc.Sobol(d=dim, scramble=True, seed=seed).random(n)
    cols = {}
    for k, (a, (lo, hi, sp)) in enumerate(ranges.items()):
        cols[a] = (np.exp(np.log(lo) + u[:, k] * (np.log(hi) - np.log(lo))) if sp == "log"
                   else lo + u[:, k] * (hi - lo))
    return [{a: float(cols[a][i]) for a in ranges} for i in range(n)]


def test_spaced_values_are_numpys_bit_for_bit():
    from sasaki.sweep.sampling import spaced

    cases = [(0.1, 3.0), (1e-3, 7.0), (0.25, 0.2500000001), (2.0, 1e6), (1.0, 1.0 + 2e-16)]
    for (lo, hi), n in itertools.product(cases, [*range(1, 40), 101, 1000, 12345]):
        j = np.arange(n)
        assert np.array_equal(spaced(lo, hi, n, "lin", j), np.linspace(lo, hi, n)), (lo, hi, n)
        assert np.array_equal(spaced(lo, hi, n, "log", j), np.geomspace(lo, hi, n)), (lo, hi, n)
        k = j[n // 3: n // 3 + 7]  # a piece alone gives the same values
        assert np.array_equal(spaced(lo, hi, n, "log", k), np.geomspace(lo, hi, n)[k])


def test_lazy_grid_points_are_the_materialised_ones():
    from sasaki.sweep.sampling import GridPoints

    defs = {"actuator.C": [0.25, 0.75, 1.5], "nominal.eps2": (0.1, 3.0, 7, "log"),
            "maneuver.T": (1.0, 8.0, 5, "lin"), "speed0": (0.3, 1.7, 13, "log")}
    full = _materialised_grid(defs)
    text = _grid('"actuator.C" = { values = [0.25, 0.75, 1.5] }\n'
                 '"nominal.eps2" = { range = [0.1, 3.0], count = 7, spacing = "log" }\n'
                 '"maneuver.T" = { range = [1.0, 8.0], count = 5 }\n'
                 'speed0 = { range = [0.3, 1.7], count = 13, spacing = "log" }')
    points = sweep.loads_spec(text).points
    assert isinstance(points, GridPoints) and len(points) == len(full) == 1365
    for a, b in [(0, 1365), (0, 1), (64, 128), (1300, 1365), (17, 18)]:
        assert points.take(a, b) == full[a:b]
    assert points[700] == full[700] and points[-1] == full[-1]
    assert points.items([3, 4, 5, 900, 1364]) == [(i, full[i]) for i in (3, 4, 5, 900, 1364)]


@pytest.mark.parametrize("method", ["uniform", "lhs", "sobol"])
def test_lazy_random_points_are_the_materialised_ones(method):
    ranges = {"actuator.C": (0.1, 2.0, "log"), "rotation_angle_deg": (10.0, 170.0, "lin"),
              "speed0": (0.0, 1.5, "lin")}
    text = (f'[sweep]\nbase = "paper"\n[random]\nmethod = "{method}"\ncount = 300\nseed = 7\n'
            '[random.axes]\n"actuator.C" = { range = [0.1, 2.0], spacing = "log" }\n'
            'rotation_angle_deg = { range = [10.0, 170.0] }\nspeed0 = { range = [0.0, 1.5] }\n')
    full = _materialised_random(method, 300, 7, ranges)
    points = sweep.loads_spec(text).points
    for a, b in [(0, 300), (64, 128), (129, 200), (0, 5), (299, 300), (128, 192)]:
        assert points.take(a, b) == full[a:b], (a, b)
    assert list(points) == full and points[150] == full[150]
    import pickle

    again = pickle.loads(pickle.dumps(points))
    assert again.take(250, 260) == full[250:260]


# ---------------------------------------------------------------- the order axes act in
def test_a_component_axis_before_its_vector_axis_acts_after_it():
    text = _grid('"maneuver.Omega0[1]" = { values = [0.5, 0.7] }\n'
                 '"maneuver.Omega0" = { values = [[0.8, -0.6, 0.4], [0.1, 0.2, 0.3]] }')
    s = sweep.loads_spec(text)
    assert s.axes == ("maneuver.Omega0[1]", "maneuver.Omega0")
    got = [s.scenario(i).Omega0 for i in range(4)]
    assert [list(w) for w in got] == [[0.8, 0.5, 0.4], [0.1, 0.5, 0.3],
                                      [0.8, 0.7, 0.4], [0.1, 0.7, 0.3]]
    a = sweep.apply_point(S.PAPER, {"maneuver.Omega0[2]": 9.0, "maneuver.Omega0": [1, 2, 3]})
    b = sweep.apply_point(S.PAPER, {"maneuver.Omega0": [1, 2, 3], "maneuver.Omega0[2]": 9.0})
    assert list(a.Omega0) == list(b.Omega0) == [1.0, 2.0, 9.0]


@pytest.mark.parametrize("fixed, axis, overwritten", [
    ('"maneuver.Omega0[1]" = 0.3', '"maneuver.Omega0" = { values = [[0.1, 0.2, 0.3]] }',
     "set.maneuver.Omega0[1]"),
    ('"actuator.C" = 0.3', '"actuator.C" = { values = [0.5, 1.0] }', "set.actuator.C"),
])
def test_a_set_field_that_an_axis_overwrites_is_refused(fixed, axis, overwritten):
    msg = _one_line_error(f'[sweep]\nbase = "paper"\n[set]\n{fixed}\n[grid]\n{axis}\n')
    assert overwritten in msg and "overwritten by the axis" in msg
    # a component on top of a set vector is a meaning of its own
    s = sweep.loads_spec('[sweep]\nbase = "paper"\n[set]\n"maneuver.Omega0" = [0.1, 0.2, 0.3]\n'
                         '[grid]\n"maneuver.Omega0[1]" = { values = [0.9] }\n')
    assert list(s.scenario(0).Omega0) == [0.1, 0.9, 0.3]


def test_the_axis_order_is_kept_in_the_normalised_spec_and_the_manifest(tmp_path):
    text = _grid('"nominal.eps2" = { values = [0.5] }\n"actuator.C" = { values = [0.5, 1.0] }',
                 'nominals = ["cubic"]\n[set]\n"output.samples" = 51')
    s = sweep.loads_spec(text)
    assert s.doc["axes"] == ["nominal.eps2", "actuator.C"] == list(s.axes)
    swapped = sweep.loads_spec(_grid('"actuator.C" = { values = [0.5, 1.0] }\n'
                                     '"nominal.eps2" = { values = [0.5] }',
                                     'nominals = ["cubic"]\n[set]\n"output.samples" = 51'))
    # the same points under other ids: another sweep
    assert swapped.fingerprint != s.fingerprint
    sweep.run(s, tmp_path / "s", workers=0, progress=False)
    assert sweep.load(tmp_path / "s").attrs["manifest"]["spec"]["axes"] == ["nominal.eps2",
                                                                            "actuator.C"]


# ---------------------------------------------------------------- inputs that mean nothing
@pytest.mark.parametrize("axis, where", [
    ("speed0 = { values = [0.5, -1.0] }", "grid.speed0"),
    ("speedT = { range = [-1.0, 1.0], count = 3 }", "grid.speedT"),
])
def test_a_negative_speed_magnitude_is_refused(axis, where):
    msg = _one_line_error(_grid(axis))
    assert where in msg and "-1.0" in msg and ">= 0" in msg
    random = ('[sweep]\nbase = "paper"\n[random]\ncount = 4\n[random.axes]\n'
              'speed0 = { range = [-1.0, 1.0] }\n')
    assert "random.axes.speed0" in _one_line_error(random)
    with pytest.raises(ScenarioError, match="speed0"):
        sweep.apply_point(S.PAPER, {"speed0": -1.0})


@pytest.mark.parametrize("text", [
    _grid('"nominal.trajectories" = { values = [["cubic"], ["natural_quintic_tension"]] }'),
    '[sweep]\nbase = "paper"\n[set]\n"nominal.trajectories" = ["cubic"]\n'
    '[grid]\n"actuator.C" = { values = [1.0] }\n',
    '[sweep]\nbase = "paper"\n[random]\ncount = 4\n[random.axes]\n'
    '"nominal.trajectories" = { range = [0.0, 1.0] }\n',
])
def test_an_axis_the_point_does_not_read_is_refused(text):
    msg = _one_line_error(text)
    assert "nominal.trajectories is not read by a sweep point" in msg and "nominals" in msg


def test_a_waypoint_base_sweeps_its_splines(tmp_path):
    from sasaki.spline import solve_spline

    (tmp_path / "wp.toml").write_text(WAYPOINTS.read_text())
    spec = tmp_path / "spec.toml"
    spec.write_text('[sweep]\nbase = "wp.toml"\nnominals = ["cubic"]\n[set]\n'
                    '"output.samples" = 201\n[grid]\n"actuator.C" = { values = [0.5, 1.0] }\n')
    s = sweep.load_spec(spec)
    rows = [sweep.run_point(s, i) for i in range(2)]
    assert [r["status"] for r in rows] == ["ok", "ok"], [r["error"] for r in rows]
    scen = s.scenario(0)
    assert scen.waypoints is not None
    direct = solve_spline(**scen.spline_data("cubic"))
    assert rows[0]["cubic.cost"] == pytest.approx(float(direct.cost), rel=1e-9)
    # C changes the tracking, not the spline
    assert rows[0]["cubic.u_L2_J"] != rows[1]["cubic.u_L2_J"]
    assert rows[1]["cubic.cost"] == rows[0]["cubic.cost"]


def test_a_sweep_whose_every_point_failed_exits_1_with_the_count(tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text('[sweep]\nbase = "paper"\nnominals = ["cubic"]\ntime_limit = 2.0\n[set]\n'
                    '"output.steps_per_sample" = 1\n[grid]\n"output.samples" = { values = [2] }\n'
                    '"actuator.C" = { values = [0.5, 1.0] }\n')
    r = subprocess.run([sys.executable, "-m", "sasaki.cli", "sweep", str(spec), "--out",
                        str(tmp_path / "out"), "--workers", "0", "--quiet"],
                       capture_output=True, text=True, timeout=120, cwd=REPO)
    assert r.returncode == 1
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "every point failed (2 of 2)" in lines[0]


# ---------------------------------------------------------------- messages
def test_a_spec_that_is_not_utf8_is_one_line_naming_the_file(tmp_path):
    spec = tmp_path / "latin1.toml"
    spec.write_bytes('# caf\u00e9\n[sweep]\nbase = "paper"\n'.encode("latin-1"))
    with pytest.raises(SpecError, match="not UTF-8") as e:
        sweep.load_spec(spec)
    assert str(spec) in str(e.value) and "\n" not in str(e.value)
    r = subprocess.run([sys.executable, "-m", "sasaki.cli", "sweep", str(spec), "--out",
                        str(tmp_path / "out"), "--workers", "0"],
                       capture_output=True, text=True, timeout=120, cwd=REPO)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "not UTF-8" in r.stderr


@pytest.mark.parametrize("bad", ["nan", "inf", "true", '"2.0"'])
def test_a_range_that_is_not_a_finite_number_is_one_line_naming_it(bad):
    msg = _one_line_error(_grid(f'"actuator.C" = {{ range = [0.1, {bad}], count = 3 }}'))
    assert "grid.actuator.C.range" in msg
    msg = _one_line_error('[sweep]\nbase = "paper"\n[random]\ncount = 4\n[random.axes]\n'
                          f'"actuator.C" = {{ range = [{bad}, 2.0] }}\n')
    assert "random.axes.actuator.C.range" in msg
