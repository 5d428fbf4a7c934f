"""The sweep command's worker options and messages: usage errors, the core cap, stderr.

Each test runs the real command line (``python -m sasaki.cli sweep``) on a
four-point spec; the fault tests (worker deaths, signals, Dask clusters that
lose their workers or scheduler) are in ``test_faults_workers.py``.
"""
from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time

import pytest
from _cli_helpers import indexed_parts, one_line

pytest.importorskip("pyarrow")
pytest.importorskip("pandas")

from sasaki import sweep  # noqa: E402

#: four points of a few milliseconds each
TINY = """
[sweep]
base = "paper"
nominals = ["natural_quintic_tension", "cubic"]
batch = 2
[set]
"output.samples" = 101
[grid]
"actuator.C" = { values = [0.25, 0.75] }
"nominal.eps2" = { values = [0.5, 2.0] }
"""


@pytest.fixture
def spec(tmp_path):
    path = tmp_path / "spec.toml"
    path.write_text(TINY)
    return path


def _sweep(spec, out, *argv: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "sasaki.cli", "sweep", str(spec), "--out",
                           str(out), *argv], capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize("argv, named", [
    (("--workers", "-1"), "--workers must be an integer >= 0, got -1"),
    (("--scheduler", "garbage"), "--scheduler must be a Dask scheduler address tcp://HOST:PORT"),
    (("--scheduler", "tcp://127.0.0.1:99999"), "got 'tcp://127.0.0.1:99999'"),
    (("--scheduler", "tcp://127.0.0.1:8786", "--wait-workers", "0"),
     "--wait-workers must be a finite number > 0, got 0.0"),
])
def test_a_bad_worker_option_is_a_usage_error_in_one_line(spec, tmp_path, argv, named):
    out = tmp_path / "store"
    r = _sweep(spec, out, *argv, timeout=60)
    assert r.returncode == 2, r.stderr
    line = one_line(r.stderr)
    assert line.startswith("sasaki sweep: ") and named in line
    assert not out.exists()  # refused before the store was opened


def test_workers_beyond_the_cores_are_capped_with_one_warning(spec, tmp_path):
    n = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    r = _sweep(spec, tmp_path / "capped", "--workers", str(n + 1), "--quiet")
    assert r.returncode == 0, r.stderr
    line = one_line(r.stderr)  # the warning shows under --quiet too
    assert f"{n + 1} workers asked for on {n} cores: starting {n}" in line
    assert "--oversubscribe" in line
    r = _sweep(spec, tmp_path / "over", "--workers", str(n + 1), "--oversubscribe")
    assert r.returncode == 0, r.stderr
    assert f"on {n + 1} workers" in r.stdout and "asked for" not in r.stderr
    a, b = sweep.load(tmp_path / "capped"), sweep.load(tmp_path / "over")
    assert list(a["point_id"]) == list(b["point_id"]) == [0, 1, 2, 3]


def test_a_serial_sweep_prints_its_own_lines_not_the_solvers(spec, tmp_path):
    r = _sweep(spec, tmp_path / "serial", "--workers", "0")
    assert r.returncode == 0, r.stderr
    lines = r.stderr.strip().splitlines()
    # the final progress line only: no newton(...) lines of the solver's ladder
    assert len(lines) == 1 and "sweep: 4/4 points" in lines[0], r.stderr
    assert "4 of 4 points computed (0 failed)" in r.stdout


def test_a_quiet_local_dask_cluster_prints_nothing_even_with_its_port_taken(spec, tmp_path):
    pytest.importorskip("distributed")
    held = socket.socket()
    try:
        # Dask's default dashboard port: taken, Dask warns that it hosts elsewhere
        try:
            held.bind(("127.0.0.1", 8787))
            held.listen()
        except OSError:
            pass  # taken already: the warning's condition holds anyway
        r = _sweep(spec, tmp_path / "dask", "--dask-local", "--workers", "1", "--quiet")
    finally:
        held.close()
    assert r.returncode == 0, r.stderr
    assert r.stderr == "" and r.stdout == ""
    assert len(sweep.load(tmp_path / "dask")) == 4


@pytest.mark.parametrize("where", ["pool", "dask-local"])
def test_ctrl_c_is_one_line_and_exit_130(tmp_path, where):
    """SIGINT to the whole process group, as a terminal's Ctrl-C sends it: the workers
    get it too, and print nothing."""
    if where == "dask-local":
        pytest.importorskip("distributed")
    spec = tmp_path / "spec.toml"  # 120 points in 60 parts: still running after the first
    spec.write_text(TINY.replace('values = [0.5, 2.0]', 'range = [0.1, 3.0], count = 60'))
    out = tmp_path / "store"
    cmd = [sys.executable, "-m", "sasaki.cli", "sweep", str(spec), "--out", str(out),
           "--workers", "2", *(["--dask-local"] if where == "dask-local" else [])]
    proc = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        while not indexed_parts(out):
            assert proc.poll() is None and time.monotonic() < deadline, proc.stderr.read()
            time.sleep(0.01)
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=30)
    assert proc.returncode == 130
    assert one_line(err) == "sasaki sweep: interrupted"
    assert 0 < len(sweep.load(out)) < 120
