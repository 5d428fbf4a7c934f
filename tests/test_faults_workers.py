"""Faults injected into real sweeps: the command line killed, workers killed, a point that
exhausts its Dask worker's memory, the scheduler killed, a cluster without workers.

Everything here is what a user runs: ``python -m sasaki.cli sweep`` on a
spawn process pool, on a local Dask cluster, or on a ``dask scheduler`` with
``dask worker`` processes started through Dask's command line.  After each
fault and at most one rerun of the same command, every point is stored
exactly once and the table equals an undisturbed run's (timing columns
aside), read back with pandas.  Each subprocess wait has a timeout.

Marked ``faults`` (``make test-faults``; not in the default run).
"""
from __future__ import annotations

import contextlib
import os
import queue
import random
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

pytest.importorskip("pyarrow")
psutil = pytest.importorskip("psutil")
pd = pytest.importorskip("pandas")

from _cli_helpers import indexed_parts  # noqa: E402

from sasaki import sweep  # noqa: E402

pytestmark = pytest.mark.faults

#: columns that measure the run, not its results
TIMING = ("seconds", "bvp_seconds", "sim_seconds", "bvp_reused")
#: 150 points in 75 parts, a few milliseconds each
SPEC = """
[sweep]
base = "paper"
nominals = ["natural_quintic_tension", "cubic"]
batch = 2
[set]
"output.samples" = 101
[grid]
"actuator.C" = { values = [0.25, 0.75, 1.5] }
"nominal.eps2" = { range = [0.1, 3.0], count = 50, spacing = "log" }
"""
POINTS = 150
#: cubic points, one of them (1.5 million samples, ~1.1 GB of states) far over
#: the Dask workers' memory limit below
POISON = """
[sweep]
base = "paper"
nominals = ["cubic"]
batch = 2
[set]
"output.steps_per_sample" = 1
[grid]
"output.samples" = {{ values = {samples} }}
"""
POISON_SAMPLES = [101, 1500000, 201, 151]
MEMORY_LIMIT = "400MB"
#: seconds any one subprocess may take
TIMEOUT = 180


def _results(df):
    return df[[c for c in df.columns if not c.endswith(TIMING)]]


@pytest.fixture(scope="module")
def spec_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("spec") / "spec.toml"
    path.write_text(SPEC)
    return path


@pytest.fixture(scope="module")
def undisturbed(spec_file, tmp_path_factory):
    """The table of the spec run serially here, without a fault."""
    out = tmp_path_factory.mktemp("undisturbed") / "store"
    sweep.run(sweep.load_spec(spec_file), out, workers=0, progress=False)
    return _results(sweep.load(out))


def _command(spec: Path, out: Path, *argv: str) -> list[str]:
    return [sys.executable, "-m", "sasaki.cli", "sweep", str(spec), "--out", str(out), *argv]


class _Cli:
    """The sweep command in a session of its own, its stderr read line by line."""

    def __init__(self, cmd: list[str]):
        self.proc = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.DEVNULL,
                                     stderr=subprocess.PIPE, text=True)
        self.lines: queue.Queue = queue.Queue()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        for line in self.proc.stderr:
            self.lines.put(line.rstrip("\n"))

    def next_line(self, timeout: float) -> str:
        """The next line of stderr, or a test failure after ``timeout`` s."""
        try:
            return self.lines.get(timeout=timeout)
        except queue.Empty:
            pytest.fail(f"no line on stderr in {timeout} s")

    def wait(self, timeout: float = TIMEOUT) -> tuple[int, list[str]]:
        """The exit code and every line of stderr not read yet."""
        code = self.proc.wait(timeout=timeout)
        self._reader.join(timeout=30)
        out = []
        while not self.lines.empty():
            out.append(self.lines.get())
        return code, out

    def close(self) -> None:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(self.proc.pid, signal.SIGKILL)
        self.proc.wait(timeout=30)


@contextlib.contextmanager
def _cli(cmd: list[str]):
    run = _Cli(cmd)
    try:
        yield run
    finally:
        run.close()


def _wait_parts(out: Path, k: int, cli: _Cli, timeout: float = TIMEOUT) -> int:
    """Wait until ``out`` has indexed ``k`` parts while the command runs; the number seen."""
    deadline = time.monotonic() + timeout
    while True:
        n = indexed_parts(out)
        if n >= k:
            return n
        assert cli.proc.poll() is None, f"the sweep ended ({cli.wait()}) before {k} parts"
        assert time.monotonic() < deadline, f"{n} parts after {timeout} s"
        time.sleep(0.01)


def _alive(procs: list) -> list:
    out = []
    for p in procs:
        with contextlib.suppress(psutil.NoSuchProcess):
            if p.is_running() and p.status() != psutil.STATUS_ZOMBIE:
                out.append(p)
    return out


def _assert_gone(procs: list, timeout: float = 30.0) -> None:
    """Every process of ``procs`` ends within ``timeout`` s (no orphan left)."""
    deadline = time.monotonic() + timeout
    while _alive(procs) and time.monotonic() < deadline:
        time.sleep(0.1)
    left = _alive(procs)
    info = []
    for p in left:
        with contextlib.suppress(psutil.NoSuchProcess):
            info.append((p.pid, p.ppid(), " ".join(p.cmdline())[:120]))
        p.kill()
    assert not left, f"orphans after {timeout} s: {info}"


def _rerun(cmd: list[str]) -> subprocess.CompletedProcess:
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=TIMEOUT)
    assert r.returncode == 0, r.stderr
    return r


def _assert_complete(out: Path, undisturbed) -> None:
    df = sweep.load(out)
    assert df["point_id"].is_unique and sorted(df["point_id"]) == list(range(POINTS))
    assert _results(df).equals(undisturbed)
    assert not list((out / "parts").glob(".part-*"))


# ---------------------------------------------------------------- the command killed
@pytest.mark.parametrize("where, sig", [
    ("pool", signal.SIGKILL), ("pool", signal.SIGTERM),
    ("dask-local", signal.SIGKILL), ("dask-local", signal.SIGTERM),
])
def test_the_command_killed_at_a_random_moment_leaves_no_process_and_resumes(
        tmp_path, spec_file, undisturbed, where, sig):
    if where == "dask-local":
        pytest.importorskip("distributed")
    out = tmp_path / "store"
    cmd = _command(spec_file, out, "--workers", "2", "--quiet",
                   *(["--dask-local"] if where == "dask-local" else []))
    # the moment: after a seeded random number of the 75 parts, at most 30
    moment = random.Random(f"{where} {sig}").randint(1, 30)
    with _cli(cmd) as cli:
        _wait_parts(out, moment, cli)
        children = psutil.Process(cli.proc.pid).children(recursive=True)
        assert len(children) >= 3  # two workers and the resource tracker at least
        assert cli.proc.poll() is None
        os.kill(cli.proc.pid, sig)  # the command only, not its process group
        code, err = cli.wait()
        _assert_gone(children)
    if sig == signal.SIGTERM:
        assert code == 143 and err == ["sasaki sweep: terminated"], (code, err)
    else:
        assert code == -signal.SIGKILL
    assert 2 * moment <= len(sweep.load(out)) < POINTS  # stopped mid-run
    _rerun(cmd)
    _assert_complete(out, undisturbed)


# ---------------------------------------------------------------- a worker killed
def test_a_pool_worker_killed_mid_batch_is_replaced_and_its_points_rerun(
        tmp_path, spec_file, undisturbed):
    out = tmp_path / "store"
    cmd = _command(spec_file, out, "--workers", "2", "--quiet")
    with _cli(cmd) as cli:
        _wait_parts(out, 3, cli)
        workers = [p for p in psutil.Process(cli.proc.pid).children()
                   if "spawn_main" in " ".join(p.cmdline())]
        assert len(workers) == 2
        assert cli.proc.poll() is None
        workers[0].kill()
        code, err = cli.wait()
    assert code == 0 and err == [], err
    _assert_complete(out, undisturbed)
    assert not (sweep.load(out)["status"] != "ok").any()
    parts = sorted((out / "parts").iterdir())
    _rerun(cmd)  # nothing left to do
    assert sorted((out / "parts").iterdir()) == parts


class _OomKiller(threading.Thread):
    """What the kernel's OOM killer does to a pool worker: ``kill -9`` of any child of
    ``pid`` whose resident memory passes ``limit`` bytes (the pids it killed in
    ``killed``)."""

    def __init__(self, pid: int, limit: int):
        super().__init__(daemon=True)
        self.parent, self.limit, self.killed = psutil.Process(pid), limit, []
        self.stop = threading.Event()

    def run(self) -> None:
        while not self.stop.wait(0.02):
            with contextlib.suppress(psutil.Error):
                for p in self.parent.children():
                    with contextlib.suppress(psutil.Error):
                        if p.memory_info().rss > self.limit:
                            p.kill()
                            self.killed.append(p.pid)


def _poison_specs(tmp: Path) -> Path:
    """The poison spec's file in ``tmp``; beside it ``clean.toml``, its other points."""
    spec = tmp / "poison.toml"
    spec.write_text(POISON.format(samples=POISON_SAMPLES))
    (tmp / "clean.toml").write_text(POISON.format(samples=[s for s in POISON_SAMPLES
                                                           if s < 10**6]))
    return spec


def _assert_poisoned(out: Path, tmp: Path, error: str) -> None:
    """``out`` holds every point of the poison spec once: the poison point (id 1) a
    failed row whose error starts with ``error``, the others what an undisturbed
    serial run of them gives, in the same schema."""
    df = sweep.load(out)
    assert sorted(df["point_id"]) == [0, 1, 2, 3] and df["point_id"].is_unique
    bad = df.set_index("point_id").loc[1]
    assert bad["status"] == "failed" and bad["error"].startswith(error)
    assert bad["cubic.bvp_status"] == "skipped" and "\n" not in bad["error"]
    sweep.run(sweep.load_spec(tmp / "clean.toml"), tmp / "clean", workers=0, progress=False)
    ref = sweep.load(tmp / "clean")
    assert list(df.columns) == list(ref.columns)
    ok = _results(df[df["status"] == "ok"]).drop(columns="point_id").reset_index(drop=True)
    # the failed row's nulls make pandas read the integer columns as floats
    pd.testing.assert_frame_equal(ok, _results(ref).drop(columns="point_id"), check_dtype=False)


def test_a_poison_point_on_a_pool_is_a_failed_row_and_the_rest_is_stored(tmp_path):
    spec = _poison_specs(tmp_path)
    out = tmp_path / "store"
    cmd = _command(spec, out, "--workers", "2", "--quiet")
    with _cli(cmd) as cli:
        oom = _OomKiller(cli.proc.pid, 400 << 20)
        oom.start()
        try:
            code, err = cli.wait()
        finally:
            oom.stop.set()
            oom.join(timeout=10)
    assert code == 0 and err == [], err
    # its batch, then the point beside the other, then the point alone
    assert len(oom.killed) >= 3
    parts = sorted((out / "parts").iterdir())
    _rerun(cmd)  # the same command again: nothing left to do
    assert sorted((out / "parts").iterdir()) == parts
    _assert_poisoned(out, tmp_path, "worker died: BrokenProcessPool: ")


# ---------------------------------------------------------------- Dask clusters
def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class _Cluster:
    """A ``dask scheduler`` and ``dask worker`` processes started through Dask's command
    line, each in a session of its own (killed with its group at the end)."""

    def __init__(self, tmp: Path, port: int):
        self.dask = Path(sys.executable).parent / "dask"
        if not self.dask.exists():
            pytest.skip("no dask command next to the interpreter")
        self.tmp, self.procs = tmp, []
        self.file = tmp / f"scheduler-{port}-{time.monotonic_ns()}.json"
        self.scheduler = self._start("scheduler", "--host", "127.0.0.1", "--port", str(port),
                                     "--scheduler-file", str(self.file),
                                     "--dashboard-address", ":0", "--no-show")
        self.address = self._address()

    def _start(self, *argv: str) -> subprocess.Popen:
        p = subprocess.Popen([str(self.dask), *argv], stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL, start_new_session=True)
        self.procs.append(p)
        return p

    def _address(self, timeout: float = 60.0) -> str:
        import json

        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            assert self.scheduler.poll() is None, "dask scheduler exited"
            with contextlib.suppress(OSError, ValueError):
                return json.loads(self.file.read_text())["address"]
            time.sleep(0.1)
        pytest.fail(f"no scheduler file after {timeout} s")

    def add_workers(self, n: int, *argv: str) -> subprocess.Popen:
        """``dask worker --nworkers n`` (one thread each); returns once they joined."""
        from distributed import Client

        with Client(self.address, timeout=30) as c:
            before = len(c.scheduler_info()["workers"])
            p = self._start("worker", "--scheduler-file", str(self.file), "--nworkers", str(n),
                            "--nthreads", "1", "--no-dashboard",
                            "--local-directory", str(self.tmp / "dask-worker"), *argv)
            c.wait_for_workers(before + n, timeout=120)
        return p

    def close(self) -> None:
        for p in reversed(self.procs):
            with contextlib.suppress(ProcessLookupError):
                os.killpg(p.pid, signal.SIGKILL)
            p.wait(timeout=30)


@contextlib.contextmanager
def _cluster(tmp: Path, port: int = 0):
    pytest.importorskip("distributed")
    c = _Cluster(tmp, port)
    try:
        yield c
    finally:
        c.close()


def test_a_poison_point_under_a_worker_memory_limit_is_a_failed_row(tmp_path):
    spec = _poison_specs(tmp_path)
    out = tmp_path / "store"
    with _cluster(tmp_path) as c:
        c.add_workers(2, "--memory-limit", MEMORY_LIMIT)
        cmd = _command(spec, out, "--scheduler", c.address, "--quiet")
        first = subprocess.run(cmd, capture_output=True, text=True, timeout=TIMEOUT)
        assert first.returncode == 0, first.stderr
        parts = sorted((out / "parts").iterdir())
        _rerun(cmd)  # the same command again: nothing left to do
    assert sorted((out / "parts").iterdir()) == parts
    _assert_poisoned(out, tmp_path, "worker died: KilledWorker: ")


def test_the_scheduler_killed_mid_run_is_one_line_and_the_same_command_resumes(
        tmp_path, spec_file, undisturbed):
    port = _free_port()
    out = tmp_path / "store"
    cmd = _command(spec_file, out, "--scheduler", f"tcp://127.0.0.1:{port}", "--quiet")
    with _cluster(tmp_path, port) as c:
        c.add_workers(2)
        with _cli(cmd) as cli:
            _wait_parts(out, 3, cli)
            assert cli.proc.poll() is None
            c.scheduler.kill()
            code, err = cli.wait()
    assert code == 1 and len(err) == 1, err
    assert err[0].startswith(f"sasaki sweep: ClusterError: lost the Dask scheduler at "
                             f"tcp://127.0.0.1:{port}")
    assert err[0].endswith("rerun the same command to resume")
    with _cluster(tmp_path, port) as c:
        c.add_workers(2)
        _rerun(cmd)
    _assert_complete(out, undisturbed)


def test_a_cluster_without_workers_says_so_at_once_and_goes_on_when_one_joins(
        tmp_path, spec_file, undisturbed):
    out = tmp_path / "store"
    with _cluster(tmp_path) as c:
        with _cli(_command(spec_file, out, "--scheduler", c.address, "--quiet")) as cli:
            line = cli.next_line(timeout=50)  # the default wait is 60 s
            assert f"sweep: waiting for Dask workers at {c.address} (60 s at most)" in line
            assert cli.proc.poll() is None  # said before any timeout
            c.add_workers(2)
            code, err = cli.wait()
    assert code == 0 and err == [], err
    _assert_complete(out, undisturbed)


def test_a_cluster_whose_workers_all_died_fails_in_one_line_after_the_wait(
        tmp_path, spec_file, undisturbed):
    out = tmp_path / "store"
    with _cluster(tmp_path) as c:
        cmd = _command(spec_file, out, "--scheduler", c.address, "--quiet",
                       "--wait-workers", "3")
        workers = c.add_workers(1)
        with _cli(cmd) as cli:
            _wait_parts(out, 3, cli)
            assert cli.proc.poll() is None
            os.killpg(workers.pid, signal.SIGKILL)  # the nanny with its worker: none restarts
            code, err = cli.wait()
        assert code == 1 and len(err) == 2, err
        assert f"every Dask worker left; waiting for workers at {c.address}" in err[0]
        assert err[1].startswith(f"sasaki sweep: ClusterError: no Dask worker at {c.address} "
                                 "for 3 s")
        assert err[1].endswith("rerun the same command to resume")
        c.add_workers(2)
        _rerun(cmd)
    _assert_complete(out, undisturbed)


def test_no_worker_at_all_fails_in_one_line_after_the_wait(tmp_path):
    out = tmp_path / "store"
    spec = tmp_path / "spec.toml"
    spec.write_text(POISON.format(samples=[101, 201]))
    with _cluster(tmp_path) as c:
        with _cli(_command(spec, out, "--scheduler", c.address, "--quiet",
                           "--wait-workers", "2")) as cli:
            code, err = cli.wait(timeout=120)
    assert code == 1 and len(err) == 2, err
    assert err[0].endswith(f"sweep: waiting for Dask workers at {c.address} (2 s at most)")
    assert err[1].startswith(f"sasaki sweep: ClusterError: no Dask worker at {c.address} for 2 s")
    assert "dask worker" in err[1] and "--wait-workers" in err[1]
    assert sweep.load(out).empty  # the store was opened; nothing computed
