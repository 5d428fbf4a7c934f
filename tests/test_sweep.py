"""Sweeps: the spec, the points, the store, resuming, kill -9, executors."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from sasaki import scenario as S

pytest.importorskip("pyarrow")
pytest.importorskip("pandas")

from _cli_helpers import indexed_parts  # noqa: E402

from sasaki import sweep  # noqa: E402
from sasaki.sweep import SpecError, StoreError  # noqa: E402

#: columns that measure the run, not the results: times, and whether a solve was reused
#: (which depends on what else the same process ran before)
TIMING = ("seconds", "bvp_seconds", "sim_seconds", "bvp_reused")

SMALL = """
[sweep]
base = "paper"
nominals = ["natural_quintic_tension", "cubic"]
batch = {batch}
[set]
"output.samples" = 101
[grid]
"actuator.C" = {{ values = [0.25, 0.75, 1.5] }}
"nominal.eps2" = {{ range = [0.1, 3.0], count = {count}, spacing = "log" }}
"""


#: the same on an SE(3) base (the numpy backend: no C compile of the SE(3) loops), a
#: grid over the actuator's C alone, so that a process solves each nominal's
#: boundary problem once (sweep.point._MEMO) and a point after the first is its two
#: tracking runs on 41 samples
SE3_SMALL = """
[sweep]
base = "se3-auv"
nominals = ["natural_quintic_tension", "cubic"]
batch = {batch}
time_limit = 600.0
[set]
"output.samples" = 41
[grid]
"actuator.C" = {{ range = [0.3, 1.2], count = {count} }}
"""
#: base -> (spec text, the --backend of its command lines, the seconds a run may take)
BASES = {"paper": (SMALL, "auto", 120), "se3-auv": (SE3_SMALL, "numpy", 900)}
_BY_BASE = ["paper", pytest.param("se3-auv", marks=pytest.mark.slow)]


def _spec(batch: int = 2, count: int = 4) -> sweep.SweepSpec:
    return sweep.loads_spec(SMALL.format(batch=batch, count=count))


def _results(df):
    keep = [c for c in df.columns if not c.endswith(TIMING)]
    return df[keep]


# ---------------------------------------------------------------- the spec
def test_grid_is_the_product_of_the_axes_first_slowest():
    s = _spec()
    assert len(s.points) == 12 and s.axes == ("actuator.C", "nominal.eps2")
    eps = [p["nominal.eps2"] for p in s.points[:4]]
    # log spacing: constant ratio, ends exact
    assert eps[0] == 0.1 and abs(eps[-1] - 3.0) <= 4e-16 * 3
    assert np.allclose(np.diff(np.log(eps)), np.log(30.0) / 3, rtol=1e-12)
    assert [p["actuator.C"] for p in s.points[::4]] == [0.25, 0.75, 1.5]
    sc = s.scenario(5)
    assert (sc.C, sc.eps2, sc.samples) == (0.75, eps[1], 101)


@pytest.mark.parametrize("method", ["uniform", "lhs", "sobol"])
def test_random_sampling_is_seeded_and_in_range(method):
    text = f"""
[sweep]
base = "paper"
[random]
method = "{method}"
count = 16
seed = 3
[random.axes]
"actuator.C" = {{ range = [0.1, 2.0], spacing = "log" }}
rotation_angle_deg = {{ range = [10.0, 170.0] }}
"""
    a, b = sweep.loads_spec(text), sweep.loads_spec(text)
    assert a.points == b.points and a.fingerprint == b.fingerprint
    C = np.array([p["actuator.C"] for p in a.points])
    ang = np.array([p["rotation_angle_deg"] for p in a.points])
    assert C.min() >= 0.1 and C.max() <= 2.0 and ang.min() >= 10 and ang.max() <= 170
    if method == "lhs":  # one sample in each of the 16 strata of every axis
        assert sorted(np.floor((ang - 10) / 10).astype(int)) == list(range(16))
    other = sweep.loads_spec(text.replace("seed = 3", "seed = 4"))
    assert other.points != a.points and other.fingerprint != a.fingerprint


def test_derived_axes_act_on_the_scenario():
    base = S.PAPER
    s = sweep.apply_point(base, {"rotation_angle_deg": 40.0, "speed0": 2.0,
                                 "inertia_scale": 2.0, "inertia_anisotropy": 3.0})
    r = S.so3.log(s.R0.T @ s.RT)
    r_base = S.so3.log(base.R0.T @ base.RT)
    assert abs(np.degrees(np.linalg.norm(r)) - 40.0) < 1e-12
    # the axis is kept
    assert np.allclose(r / np.linalg.norm(r), r_base / np.linalg.norm(r_base), atol=1e-12)
    assert abs(np.linalg.norm(s.Omega0) - 2.0) < 1e-15
    lam = np.linalg.eigvalsh(s.J)
    assert abs(lam[-1] / lam[0] - 3.0) < 1e-12
    # geometric mean scaled by 2, principal axes (diagonal here) kept
    g0 = np.exp(np.log(np.diag(base.J)).mean())
    assert abs(np.exp(np.log(lam).mean()) - 2 * g0) < 1e-14
    assert np.abs(s.J - np.diag(np.diag(s.J))).max() < 1e-15
    e = sweep.apply_point(base, {"plant_J_error_00": 0.1, "plant_J_error_01": 0.05,
                                 "plant_C_error": -0.5})
    J = base.J
    assert abs(e.plant_J[0, 0] - 1.1 * J[0, 0]) < 1e-15
    assert abs(e.plant_J[0, 1] - 0.05 * np.sqrt(J[0, 0] * J[1, 1])) < 1e-15
    assert e.plant_J[1, 0] == e.plant_J[0, 1] and e.plant_C == 0.375
    assert e.model_error and np.array_equal(e.J, J)


def _same_scenario(a, b) -> bool:
    import dataclasses

    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if f.name == "extra":  # how rotations print (see apply_point)
            continue
        if isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
            if x is None or y is None or not np.array_equal(x, y):
                return False
        elif x != y:
            return False
    return True


@pytest.mark.parametrize("point", [
    {"actuator.C": 0.7, "nominal.eps2": 0.4, "rotation_angle_deg": 123.0},  # one validation
    {"maneuver.Omega0[1]": 0.3, "speed0": 1.2, "plant_K_error": 0.2},        # speed0 reads Omega0
    {"actuator.C": 0.7, "plant_C_error": -0.3, "inertia_scale": 1.5},         # ... C
    {"vehicle.J": [[2.0, 0.0, 0.0], [0.0, 3.0, 0.0], [0.0, 0.0, 4.0]], "plant_J_error_01": 0.1},
    {"actuator.C": 0.7, "inertia_anisotropy": 2.0, "speedT": 0.7},           # one validation
    {"maneuver.T": 3.0, "plant_J_error_01": 0.05, "plant_J_error_22": -0.1},  # one validation
    {"maneuver.RT": [0.1, 0.2, 0.3], "speed0": 1.0, "plant_C_error": 0.2},  # one, a rotation
])
def test_derived_axes_in_one_validation_give_the_two_step_scenario(point):
    """apply_point sets field and derived axes in one Scenario.with_ where no field axis
    changes what a derived one reads: the same scenario, field for field, as setting
    the fields first and deriving from the result."""
    from sasaki.sweep.spec import _DERIVED_READS, DERIVED, derived_changes

    assert all(any(k.startswith(p) for p in _DERIVED_READS) for k in DERIVED)
    fields = {k: v for k, v in point.items() if k not in DERIVED}
    first = sweep.apply_point(S.PAPER, fields)
    d = {k: float(v) for k, v in point.items() if k in DERIVED}
    two_step = first.with_(**derived_changes(first, d))
    assert _same_scenario(sweep.apply_point(S.PAPER, point), two_step)


def test_a_field_axis_error_is_named_before_a_derived_one():
    from sasaki.errors import ScenarioError

    with pytest.raises(ScenarioError, match="actuator.C"):
        sweep.apply_point(S.PAPER, {"actuator.C": -1.0, "inertia_anisotropy": 0.5})
    with pytest.raises(ScenarioError, match="inertia_anisotropy"):
        sweep.apply_point(S.PAPER, {"actuator.C": 1.0, "inertia_anisotropy": 0.5})


def test_vector_components_are_axes():
    s = sweep.apply_point(S.PAPER, {"maneuver.Omega0[1]": 0.25, "disturbance.constant[2]": 0.1})
    assert np.array_equal(s.Omega0, [0.8, 0.25, 0.4])
    assert np.array_equal(s.disturbance, [0.0, 0.0, 0.1])


@pytest.mark.parametrize("text, where", [
    ('[sweep]\nbase = "paper"\nbogus = 1\n[grid]\n"actuator.C" = { values = [1.0] }',
     "sweep: unknown key(s) ['bogus']"),
    ('[sweep]\nbase = "nowhere.toml"\n[grid]\n"actuator.C" = { values = [1.0] }', "sweep.base"),
    ('[sweep]\nbase = "paper"\n[grid]\n"actuator.Q" = { values = [1.0] }', "grid.actuator.Q"),
    ('[sweep]\nbase = "paper"\n[grid]\n"actuator.C" = { values = [-1.0] }', "grid.actuator.C"),
    ('[sweep]\nbase = "paper"\n[grid]\n"actuator.C" = { range = [2.0, 1.0], count = 3 }',
     "grid.actuator.C.range"),
    ('[sweep]\nbase = "paper"\n[grid]\n"actuator.C" = { range = [0.0, 1.0], count = 3, '
     'spacing = "log" }', "grid.actuator.C.range"),
    ('[sweep]\nbase = "paper"\n[grid]\n"actuator.C" = { range = [0.1, 1.0], count = 0 }',
     "grid.actuator.C.count"),
    ('[sweep]\nbase = "paper"\n[grid]\n"actuator.C" = { range = [0.1, 1.0], count = 2, '
     'spacing = "cubic" }', "grid.actuator.C.spacing"),
    ('[sweep]\nbase = "paper"\n[random]\nmethod = "halton"\ncount = 4\n[random.axes]\n'
     '"actuator.C" = { range = [0.1, 1.0] }', "random.method"),
    ('[sweep]\nbase = "paper"\n[random]\ncount = 4\n[random.axes]\n'
     'inertia_anisotropy = { range = [0.5, 2.0] }', "random.axes.inertia_anisotropy"),
    ('[sweep]\nbase = "paper"\nnominals = ["septic"]\n[grid]\n"actuator.C" = { values = [1.0] }',
     "sweep.nominals"),
    ('[sweep]\nbase = "paper"\ntime_limit = 0\n[grid]\n"actuator.C" = { values = [1.0] }',
     "sweep.time_limit"),
    ('[sweep]\nbase = "paper"\n[set]\n"output.samples" = 1\n[grid]\n'
     '"actuator.C" = { values = [1.0] }', "output.samples"),
    ('[sweep]\nbase = "paper"\n', "exactly one of [grid] and [random]"),
    ('[sweep]\nbase = "paper"\n[grid]\n"actuator.C" = { values = [1.0] }\n[extra]\n',
     "unknown table(s) ['extra']"),
])
def test_a_malformed_spec_is_one_line_naming_the_field(text, where):
    with pytest.raises(SpecError) as e:
        sweep.loads_spec(text)
    assert where in str(e.value) and "\n" not in str(e.value)


# ---------------------------------------------------------------- points
def test_a_solve_is_reused_only_for_the_same_boundary_problem():
    from sasaki.sweep import point

    point._MEMO.clear()
    s = _spec(batch=1, count=2)  # C changes the tracking only, eps2 the quintic's problem
    rows = [sweep.run_point(s, i) for i in range(4)]
    assert [r["cubic.bvp_reused"] for r in rows] == [0, 1, 1, 1]
    assert [r["natural_quintic_tension.bvp_reused"] for r in rows] == [0, 0, 1, 1]
    # a reused solution gives the row a new solve gives
    point._MEMO.clear()
    fresh = sweep.run_point(s, 3)
    for k, v in rows[3].items():
        if not k.endswith(TIMING):
            assert fresh[k] == v, k


def test_an_impossible_point_is_a_failed_row():
    text = """
[sweep]
base = "paper"
nominals = ["cubic"]
time_limit = 2.0
[set]
"output.steps_per_sample" = 1
[grid]
"output.samples" = { values = [101, 2] }
"""
    s = sweep.loads_spec(text)
    rows = [sweep.run_point(s, i) for i in range(2)]
    assert rows[0]["status"] == "ok" and rows[0]["error"] is None
    bad = rows[1]
    assert bad["status"] == "failed" and bad["cubic.bvp_status"] == "ok"
    # one CF4 step over the whole horizon is refused: the error class and its one line
    assert bad["error"].startswith("cubic: AccuracyError: ") and "\n" not in bad["error"]


def test_the_point_time_budget_is_honoured():
    # a budget far below one solve (10 us; a solve takes 0.5 ms or more on the fastest
    # machine seen, 2026-12-24, where 2 ms let the quintic's finish): every solve
    # stops at its limit, and the point with them: nothing is simulated
    s = sweep.loads_spec(SMALL.format(batch=1, count=1).replace(
        'batch = 1', 'batch = 1\ntime_limit = 1e-5'))
    from sasaki.sweep import point

    point._MEMO.clear()  # solved before in this process, a solve would be reused, in no time
    row = sweep.run_point(s, 0)
    assert row["status"] == "failed"
    for n in ("natural_quintic_tension", "cubic"):
        assert row[f"{n}.bvp_status"] in ("BVPConvergenceError", "TimeoutError")
        assert "time" in row[f"{n}.error"], row[f"{n}.error"]  # its budget or its limit
        assert row.get(f"{n}.bvp_iterations") is None and row.get(f"{n}.sim_seconds") is None


# ---------------------------------------------------------------- the store
def test_serial_and_pool_give_identical_tables(tmp_path):
    s = _spec(batch=2)
    a = sweep.run(s, tmp_path / "serial", workers=0, progress=False)
    b = sweep.run(s, tmp_path / "pool", workers=2, progress=False)
    assert a["computed"] == b["computed"] == 12 and b["workers"] == 2
    # the running time excludes the pool's start (spawn, libraries) and shutdown
    assert 0 < b["running_seconds"] < b["seconds"] and a["running_seconds"] <= a["seconds"]
    da, db = sweep.load(tmp_path / "serial"), sweep.load(tmp_path / "pool")
    assert list(da["point_id"]) == list(range(12))
    assert _results(da).equals(_results(db))
    assert (da["status"] == "ok").all()
    # the paper's point (C = 0.75, eps2 = 0.5 is not on this grid; C alone changes u)
    assert len(set(da["cubic.u_L2_J"])) == 3


def test_rerun_computes_only_missing_points_and_refuses_another_spec(tmp_path):
    s = _spec(batch=3)
    out = tmp_path / "store"
    first = sweep.run(s, out, workers=0, progress=False)
    assert first["computed"] == 12
    parts = sorted((out / "parts").iterdir())
    parts[1].unlink()  # as if that batch had never finished
    again = sweep.run(s, out, workers=0, progress=False)
    assert again["computed"] == 3
    assert sweep.run(s, out, workers=0, progress=False)["computed"] == 0
    df = sweep.load(out)
    assert list(df["point_id"]) == list(range(12))
    other = _spec(batch=3, count=5)
    with pytest.raises(StoreError, match="a different spec"):
        sweep.run(other, out, workers=0, progress=False)
    forced = sweep.run(other, out, workers=0, progress=False, force=True)
    assert forced["computed"] == 15 and len(sweep.load(out)) == 15
    m = sweep.load(out).attrs["manifest"]
    assert m["fingerprint"] == other.fingerprint and m["points"] == 15
    assert len(m["generated"]) == 64 and m["tolerances"]["time_limit"] == 20.0


@pytest.mark.parametrize("base", _BY_BASE)
def test_kill_9_then_rerun_gives_every_point_exactly_once(tmp_path, repo_root, base):
    text, backend, timeout = BASES[base]
    # paper: 90 points, one part each, killed after 5; SE(3): 6 points, killed after 2
    total, killed_after = (90, 5) if base == "paper" else (6, 2)
    spec = tmp_path / "spec.toml"
    spec.write_text(text.format(batch=1, count=total // 3 if base == "paper" else total))
    out = tmp_path / "store"
    cmd = [sys.executable, "-m", "sasaki.cli", "sweep", str(spec), "--out", str(out),
           "--workers", "1", "--quiet", "--backend", backend]
    proc = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE)
    deadline = time.monotonic() + timeout / 2
    while time.monotonic() < deadline:
        if indexed_parts(out) >= killed_after:
            break
        assert proc.poll() is None, proc.stderr.read().decode()
        time.sleep(0.005)
    os.killpg(proc.pid, signal.SIGKILL)  # the CLI and its pool's workers, mid-run
    proc.wait()
    done = len(sweep.load(out))
    assert killed_after <= done < total
    rerun = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    assert rerun.returncode == 0, rerun.stderr
    df = sweep.load(out)
    assert sorted(df["point_id"]) == list(range(total))
    if base != "paper":  # the resumed table is the one an undisturbed run gives
        whole = tmp_path / "whole"
        sweep.run(sweep.load_spec(spec), whole, workers=0, progress=False, backend=backend)
        assert _results(df).equals(_results(sweep.load(whole)))
    assert df["point_id"].is_unique
    assert not list((out / "parts").glob(".part-*"))


def test_cli_refuses_another_spec_with_a_message(tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text(SMALL.format(batch=6, count=2))
    out = tmp_path / "store"
    cmd = [sys.executable, "-m", "sasaki.cli", "sweep", str(spec), "--out", str(out),
           "--workers", "0", "--quiet"]
    assert subprocess.run(cmd, capture_output=True).returncode == 0
    spec.write_text(SMALL.format(batch=6, count=3))
    r = subprocess.run(cmd, capture_output=True, text=True)
    assert r.returncode == 2 and "holds another sweep (a different spec)" in r.stderr
    assert "--force" in r.stderr
    bad = tmp_path / "bad.toml"
    bad.write_text('[sweep]\nbase = "paper"\n[grid]\n"actuator.C" = { values = [0.0] }\n')
    r = subprocess.run([*cmd[:4], str(bad), *cmd[5:]], capture_output=True, text=True)
    assert r.returncode == 2 and "grid.actuator.C" in r.stderr  # bad input
    assert len(r.stderr.strip().splitlines()) == 1


def test_dask_local_cluster_gives_the_same_table(tmp_path):
    pytest.importorskip("distributed")
    s = _spec(batch=3)
    sweep.run(s, tmp_path / "serial", workers=0, progress=False)
    st = sweep.run(s, tmp_path / "dask", workers=2, dask_local=True, progress=False)
    assert st["workers"] == 2 and 0 < st["running_seconds"] < st["seconds"]
    assert _results(sweep.load(tmp_path / "serial")).equals(_results(sweep.load(tmp_path / "dask")))


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize("base", _BY_BASE)
def test_a_real_dask_deployment_on_localhost(tmp_path, base):
    """The command line on a ``dask scheduler`` and two ``dask worker`` processes gives
    the table of the local pool and, on SE(3), of the serial run."""
    pytest.importorskip("distributed")
    text, backend, timeout = BASES[base]
    bindir = Path(sys.executable).parent
    dask = bindir / "dask"
    if not dask.exists():
        pytest.skip("no dask command next to the interpreter")
    port = _free_port()
    addr = f"tcp://127.0.0.1:{port}"
    env = {**os.environ}
    procs = [subprocess.Popen([str(dask), "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--dashboard-address", ":0", "--no-show"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env,
                              start_new_session=True)]
    try:
        for _ in range(2):
            procs.append(subprocess.Popen(
                [str(dask), "worker", addr, "--nthreads", "1", "--nworkers", "1",
                 "--no-dashboard", "--local-directory", str(tmp_path / "dask-worker")],
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env,
                start_new_session=True))
        _wait_for_workers(addr, 2)
        spec = tmp_path / "spec.toml"
        spec.write_text(text.format(batch=3, count=4) if base == "paper"
                        else text.format(batch=2, count=4))
        r = subprocess.run([sys.executable, "-m", "sasaki.cli", "sweep", str(spec), "--out",
                            str(tmp_path / "cluster"), "--scheduler", addr, "--backend",
                            backend], capture_output=True, text=True, timeout=timeout)
        assert r.returncode == 0, r.stderr
        assert "on 2 workers" in r.stdout
        sweep.run(sweep.load_spec(spec), tmp_path / "pool", workers=2, progress=False,
                  backend=backend)
        a, b = sweep.load(tmp_path / "cluster"), sweep.load(tmp_path / "pool")
        assert _results(a).equals(_results(b))
        if base != "paper":
            sweep.run(sweep.load_spec(spec), tmp_path / "serial", workers=0, progress=False,
                      backend=backend)
            c = sweep.load(tmp_path / "serial")
            assert _results(a).equals(_results(c))
            assert (c["status"] == "ok").all() and len(c) == 4
            assert len(set(c["cubic.M_L2_I"])) == 4  # C changes the command
    finally:
        for p in reversed(procs):
            os.killpg(p.pid, signal.SIGTERM)
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait()


def _wait_for_workers(addr: str, n: int, timeout: float = 60.0) -> None:
    from distributed import Client

    deadline = time.monotonic() + timeout
    while True:
        try:
            with Client(addr, timeout=5) as c:
                c.wait_for_workers(n, timeout=max(1.0, deadline - time.monotonic()))
                return
        except OSError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.2)


def test_plots_of_a_grid_and_of_random_samples(tmp_path):
    from sasaki.sweep.plot import plot

    s = _spec(batch=6, count=2)
    sweep.run(s, tmp_path / "grid", workers=0, progress=False)
    heat = plot(tmp_path / "grid", "M_L2_J")
    curves = plot(tmp_path / "grid", axes=("nominal.eps2",), stem=tmp_path / "curves")
    text = SMALL.format(batch=6, count=2).split("[grid]")[0] + """
[random]
count = 6
[random.axes]
rotation_angle_deg = { range = [30.0, 150.0] }
"actuator.C" = { range = [0.3, 1.5] }
"""
    sweep.run(sweep.loads_spec(text), tmp_path / "random", workers=0, progress=False)
    dots = plot(tmp_path / "random")
    for paths in (heat, curves, dots):
        assert [p.suffix for p in paths] == [".png", ".pdf"]
        assert all(p.stat().st_size > 1000 for p in paths)
    assert heat[0].name == "sweep_M_L2_J.png"
    with pytest.raises(ValueError, match="no column 'nominal.eps1'"):
        plot(tmp_path / "grid", axes=("nominal.eps1",))
    from sasaki.cli import main

    assert main(["sweep", "plot", str(tmp_path / "grid"), "--metric", "max_etau_J",
                 "--nominals", "cubic", "natural_quintic_tension",
                 "--out", str(tmp_path / "cli")]) == 0
    assert (tmp_path / "cli.pdf").is_file()


def test_builtin_studies_parse_and_their_torque_scale_is_the_papers():
    from sasaki.command import torque
    from sasaki.experiment import plan
    from sasaki.layouts import slices
    from sasaki.sweep.studies import BUILTIN, PEAK_TORQUE

    specs = {k: sweep.loads_spec(v, k) for k, v in BUILTIN.items()}
    assert {k: len(s.points) for k, s in specs.items()} == {"paper-claim": 2048,
                                                            "robustness": 2048,
                                                            "se3-claim": 2048,
                                                            "se3-robustness": 2048}
    sol = plan(S.PAPER, "natural_quintic_tension")
    Y = sol(np.linspace(0.0, S.PAPER.T, 4001))
    W1 = Y[:, slices("quintic_tension")["W1"]]
    peak = np.linalg.norm(torque(S.PAPER.J, W1), axis=-1).max()
    assert abs(peak - PEAK_TORQUE) < 0.005 * PEAK_TORQUE
    d = np.array([specs["robustness"].scenario(i).disturbance for i in range(64)])
    assert np.linalg.norm(d, axis=1).max() <= 0.1 * PEAK_TORQUE


def test_findings_count_the_winners(tmp_path):
    from sasaki.sweep.studies import findings

    sweep.run(_spec(batch=12), tmp_path / "s", workers=0, progress=False)
    df = sweep.load(tmp_path / "s")
    f = findings(df)
    q, c = df["natural_quintic_tension.M_L2_J"], df["cubic.M_L2_J"]
    assert f["wins"]["M_L2_J"]["natural_quintic_tension"] == (q < c).mean()
    assert f["points"] == f["ok"] == 12
    assert set(f["by_axis"]) == {"actuator.C", "nominal.eps2"}


_BLOCK = """
import sys
class Block:
    def find_spec(self, name, path=None, target=None):
        if name.split('.')[0] in ('pandas', 'pyarrow', 'tqdm', 'dask', 'distributed'):
            raise ModuleNotFoundError(name)
sys.meta_path.insert(0, Block())
"""


def test_without_the_extra_the_package_imports_and_sweep_names_the_extra(tmp_path, monkeypatch,
                                                                         capsys):
    code = _BLOCK + (
        "import sasaki, sasaki.sweep, sasaki.cli\n"
        "s = sasaki.sweep.loads_spec('[sweep]\\nbase = \"paper\"\\n[grid]\\n"
        "\"actuator.C\" = { values = [1.0] }\\n')\n"
        "print(len(s.points))\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.strip() == "1", r.stderr
    import importlib.util

    from sasaki import cli

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "pyarrow" else real(name, *a))
    code = cli.main(["sweep", "spec.toml", "--out", str(tmp_path / "o")])
    assert code == 2
    assert "needs pyarrow; install the extra with: pip install 'sasaki[sweep]'" in \
        capsys.readouterr().err


def test_progress_lines_off_a_terminal_and_the_bar_on_one(tmp_path, monkeypatch, caplog, capsys):
    import importlib
    import logging

    R = importlib.import_module("sasaki.sweep.run")  # the module, not sasaki.sweep.run()

    monkeypatch.setattr(R, "LOG_EVERY", 0.0)  # every batch, instead of once a minute
    with caplog.at_level(logging.INFO, logger="sasaki"):
        sweep.run(_spec(batch=4), tmp_path / "log", workers=0, progress=False)
    lines = [r.getMessage() for r in caplog.records if r.getMessage().startswith("sweep:")]
    assert lines[0].startswith("sweep: 4/12 points, ") and "points/s, ETA" in lines[0]
    assert lines[-1].startswith("sweep: 12/12 points") and lines[-1].endswith("0 failed")
    sweep.run(_spec(batch=4), tmp_path / "bar", workers=0, progress=True)
    err = capsys.readouterr().err
    assert "12/12" in err and "failed=0" in err


def test_pool_workers_start_with_one_blas_thread_and_the_parent_keeps_its_env(monkeypatch):
    import importlib

    R = importlib.import_module("sasaki.sweep.run")
    monkeypatch.setenv("OPENBLAS_NUM_THREADS", "7")
    monkeypatch.delenv("OMP_NUM_THREADS", raising=False)
    with R.executor(_spec(), "auto", 2, None, False) as (ex, n):
        seen = [ex.submit(_env, k).result() for k in R.BLAS_ENV]
        # spawned, not forked: the worker imported numpy after its environment was set
        method = ex.submit(_start_method).result()
    assert n == 2 and seen == ["1", "1", "1"] and method == "spawn"
    assert os.environ["OPENBLAS_NUM_THREADS"] == "7" and "OMP_NUM_THREADS" not in os.environ


def _env(key: str) -> str | None:
    return os.environ.get(key)


def _start_method() -> str:
    import multiprocessing

    return multiprocessing.get_start_method()


def _thread_faults(thresholds: dict[int, int] | None) -> int:
    """Minor page faults of this thread while it allocates and frees a 1 MiB array
    50 times (after 20 times), under ``thresholds`` (glibc mallopt; None: as the
    worker has them)."""
    import ctypes
    import resource

    import numpy as np

    if thresholds:
        for k, v in thresholds.items():
            ctypes.CDLL("libc.so.6").mallopt(k, v)
    for k in range(70):
        if k == 20:  # the arena's first growth is not what is measured
            before = resource.getrusage(resource.RUSAGE_THREAD).ru_minflt
        a = np.ones(1 << 17)  # 1 MiB, touched
        del a
    return resource.getrusage(resource.RUSAGE_THREAD).ru_minflt - before


def _dask_config(key: str):
    import dask

    return dask.config.get(key)


def test_dask_workers_keep_their_arrays_mapped(tmp_path):
    """The Dask/pool gap: with Dask's MALLOC_TRIM_THRESHOLD_ (which fixes the
    mmap threshold at 128 KiB) a task thread faults in every page of every array
    it allocates; the sweep's worker init raises both thresholds (run._tune_malloc)."""
    pytest.importorskip("distributed")
    import importlib
    import platform

    if platform.libc_ver()[0] != "glibc":
        pytest.skip("mallopt thresholds are glibc's")
    R = importlib.import_module("sasaki.sweep.run")
    dask_values = {R.M_TRIM_THRESHOLD: 65536, R.M_MMAP_THRESHOLD: 128 << 10}
    with R.executor(_spec(), "auto", 1, None, True) as (ex, _):
        ours = ex.submit(_thread_faults, None).result()
        theirs = ex.submit(_thread_faults, dask_values).result()
        again = ex.submit(_thread_faults, R.MALLOC_THRESHOLDS).result()
        config = {k: ex.submit(_dask_config, k).result() for k in R.LOCAL_DASK_CONFIG}
        # a worker that joins late tunes on its first task: run_batch sees it is in one
        in_worker = ex.submit(R._in_dask_worker).result()
    assert in_worker and not R._in_dask_worker()
    # the local cluster's workers run without the profiler, with slow periodic checks
    assert config == R.LOCAL_DASK_CONFIG
    # 50 arrays of 256 pages: every page faulted with Dask's values; with ours at most
    # a few, when one of the worker's other threads took the freed block (seen once
    # or twice in a worker's first task)
    assert theirs >= 50 * 200, theirs
    assert ours < 5 * 256 and again < 5 * 256, (ours, again)
