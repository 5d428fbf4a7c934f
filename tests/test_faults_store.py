"""Faults of the sweep store with the real command line on a real process pool
(``make test-faults``): two writers at once, damaged and stray parts, each
followed by one rerun that must leave every point exactly once and the table of
an undisturbed run (timing columns aside), read back with pandas."""
from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import time
from pathlib import Path

import pytest

pd = pytest.importorskip("pandas")
pytest.importorskip("pyarrow")

import _store_helpers as H  # noqa: E402

from sasaki import sweep  # noqa: E402

pytestmark = pytest.mark.faults

#: 24 points in 8 parts of 3
TEXT = H.SPEC.format(batch=3, count=8)
POINTS = 24


@pytest.fixture(scope="module")
def spec_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("spec") / "spec.toml"
    path.write_text(TEXT)
    return path


@pytest.fixture(scope="module")
def unbatched(tmp_path_factory) -> Path:
    """The spec without its batch size: one worker runs parts of 12 points, two of 6, so
    the parts of two writers overlap (as the first and last point named them)."""
    path = tmp_path_factory.mktemp("spec") / "unbatched.toml"
    path.write_text(TEXT.replace("batch = 3\n", ""))
    assert "batch" not in path.read_text()
    return path


@pytest.fixture(scope="module")
def baseline(tmp_path_factory, spec_file) -> Path:
    """An undisturbed run of the CLI on a pool of two workers."""
    out = tmp_path_factory.mktemp("store") / "baseline"
    r = subprocess.run(H.sweep_cmd(spec_file, "--out", out, "--workers", "2", "--quiet"),
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    return out


def _indexed_rows(out: Path):
    """The rows of the parts the store's index names, each file read by pandas."""
    lines = (out / "parts" / "index.jsonl").read_text().splitlines()
    return pd.concat([pd.read_parquet(out / "parts" / json.loads(x)["part"]) for x in lines])


def _assert_every_point_once_as_undisturbed(out: Path, baseline: Path) -> None:
    df = sweep.load(out)
    assert list(df["point_id"]) == list(range(POINTS))
    assert H.results(df).equals(H.results(sweep.load(baseline)))
    raw = _indexed_rows(out)
    assert sorted(raw["point_id"]) == list(range(POINTS))  # each point in exactly one part


def _wait_for(cond, proc: subprocess.Popen, what: str, timeout: float = 120.0) -> None:
    deadline = time.monotonic() + timeout
    while not cond():
        assert proc.poll() is None, f"the run ended before {what}: {proc.stderr.read()}"
        assert time.monotonic() < deadline, f"no {what} in {timeout} s"
        time.sleep(0.005)


def _lock_pid(out: Path) -> int | None:
    try:
        return json.loads((out / ".lock").read_text())["pid"]
    except (OSError, ValueError, KeyError):
        return None


def _popen(spec_file: Path, out: Path, workers: int) -> subprocess.Popen:
    return subprocess.Popen(H.sweep_cmd(spec_file, "--out", out, "--workers", str(workers),
                                      "--quiet"),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)


def _end(procs: list[subprocess.Popen]) -> None:
    """Let stopped runs go on, and end any still running (a failed test)."""
    for p in procs:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGCONT)
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()


def _assert_refused_by(r_code: int, err: str, holder: subprocess.Popen) -> None:
    lines = err.strip().splitlines()
    assert r_code == 2 and len(lines) == 1, err
    assert f"pid {holder.pid} on host {socket.gethostname()}" in lines[0]
    assert "in use by another sweep" in lines[0]


def test_two_writers_started_at_once_one_refused_every_point_once(unbatched, tmp_path,
                                                                 baseline):
    out = tmp_path / "store"
    procs = [_popen(unbatched, out, 1), _popen(unbatched, out, 2)]
    try:
        _wait_for(lambda: _lock_pid(out) in [p.pid for p in procs], procs[0], "lock holder")
        holder = next(p for p in procs if p.pid == _lock_pid(out))
        other = next(p for p in procs if p is not holder)
        # the holder paused while it holds the lock: the other cannot have finished first
        os.kill(holder.pid, signal.SIGSTOP)
        err = other.communicate(timeout=120)[1]
        _assert_refused_by(other.returncode, err, holder)
        os.kill(holder.pid, signal.SIGCONT)
        err = holder.communicate(timeout=300)[1]
        assert holder.returncode == 0, err
    finally:
        _end(procs)
    _assert_every_point_once_as_undisturbed(out, baseline)
    assert not (out / ".lock").exists()


def test_a_second_writer_after_the_first_part_is_refused(unbatched, tmp_path, baseline):
    out = tmp_path / "store"
    first = _popen(unbatched, out, 2)
    procs = [first]
    try:
        index = out / "parts" / "index.jsonl"
        _wait_for(lambda: index.is_file() and index.read_bytes().count(b"\n") >= 1, first,
                  "first part")
        os.kill(first.pid, signal.SIGSTOP)
        second = _popen(unbatched, out, 1)
        procs.append(second)
        err = second.communicate(timeout=120)[1]
        _assert_refused_by(second.returncode, err, first)
        os.kill(first.pid, signal.SIGCONT)
        assert first.wait(timeout=300) == 0, first.stderr.read()
    finally:
        _end(procs)
    _assert_every_point_once_as_undisturbed(out, baseline)
    # a later rerun has nothing left to do
    r = subprocess.run(H.sweep_cmd(unbatched, "--out", out, "--workers", "1"),
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0 and f"0 of {POINTS} points computed" in r.stdout, r.stderr


def _stray(out: Path) -> Path:
    first = H.part_files(out)[0]
    for name in (f"{first.stem} (copy).parquet", f"{first.stem}.bak.parquet"):
        (out / "parts" / name).write_bytes(first.read_bytes())
    return first


def _torn_index(out: Path) -> Path:
    """As if killed between a part's rename and the end of its index line."""
    index = out / "parts" / "index.jsonl"
    text = index.read_text()
    last = json.loads(text.splitlines()[-1])["part"]
    index.write_text(text[: text.rindex("{") + 30])
    return out / "parts" / last


#: fault -> (what it does to a store, points the rerun computes, its log line says)
FAULTS = {
    "truncated": (lambda out: _victim(out, H.truncate), 3, "1 damaged part(s)"),
    "garbage": (lambda out: _victim(out, H.garbage), 3, "1 damaged part(s)"),
    "flipped byte": (lambda out: _victim(out, H.flip_data_byte), 3, "1 damaged part(s)"),
    "stray copies": (_stray, 0, None),
    "torn index line": (_torn_index, 3, "1 part(s) not in the index"),
}


def _victim(out: Path, damage) -> Path:
    victim = H.part_files(out)[3]
    damage(victim)
    return victim


@pytest.mark.parametrize("fault", list(FAULTS))
def test_after_a_fault_one_rerun_gives_the_undisturbed_table(spec_file, tmp_path, baseline,
                                                             fault):
    out = H.copy_store(baseline, tmp_path / "store")
    hurt, computed, said = FAULTS[fault]
    victim = hurt(out)
    r = subprocess.run(H.sweep_cmd(spec_file, "--out", out, "--workers", "2"),
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert f"{computed} of {POINTS} points computed" in r.stdout
    noted = [x for x in r.stderr.splitlines() if "sweep store" in x]
    if said is None:
        assert not noted, r.stderr
    else:
        assert len(noted) == 1 and said in noted[0] and victim.name in noted[0], r.stderr
    _assert_every_point_once_as_undisturbed(out, baseline)
    v = subprocess.run(H.sweep_cmd("--verify", out), capture_output=True, text=True, timeout=120)
    assert v.returncode == 0 and ": intact;" in v.stdout.splitlines()[-1], v.stdout
