"""The sweep store: one writer at a time, only indexed parts read, damage seen and recovered,
manifests that are not a sweep's, the format before the part index, ``--verify``."""
from __future__ import annotations

import hashlib
import json
import logging
import os
import signal
import socket
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("pyarrow")
pytest.importorskip("pandas")

from _store_helpers import (  # noqa: E402
    SPEC,
    copy_store,
    flip_data_byte,
    garbage,
    part_files,
    results,
    truncate,
)

from sasaki import sweep  # noqa: E402
from sasaki.cli import main  # noqa: E402
from sasaki.sweep import StoreError  # noqa: E402
from sasaki.sweep.point import columns  # noqa: E402
from sasaki.sweep.run import axis_types, manifest  # noqa: E402
from sasaki.sweep.store import Store  # noqa: E402

#: 6 points in 3 parts of 2
TEXT = SPEC.format(batch=2, count=2)


@pytest.fixture(scope="module")
def spec() -> sweep.SweepSpec:
    return sweep.loads_spec(TEXT)


@pytest.fixture(scope="module")
def baseline(tmp_path_factory, spec) -> Path:
    """An undisturbed store of :data:`TEXT` (copied, never changed, by the tests)."""
    out = tmp_path_factory.mktemp("store") / "baseline"
    assert sweep.run(spec, out, workers=0, progress=False)["computed"] == 6
    return out


@pytest.fixture
def store(tmp_path, baseline) -> Path:
    return copy_store(baseline, tmp_path / "store")


def _assert_complete(out: Path, baseline: Path) -> None:
    df = sweep.load(out)
    assert list(df["point_id"]) == list(range(6))
    assert results(df).equals(results(sweep.load(baseline)))


def _rerun(spec, out: Path, caplog) -> tuple[dict, list[str]]:
    """Resume ``out``; the run's stats and the store's warning lines."""
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="sasaki"):
        stats = sweep.run(spec, out, workers=0, progress=False)
    return stats, [r.getMessage() for r in caplog.records if r.levelno >= logging.WARNING]


# ----------------------------------------------------------------- one writer
def _open(spec, out: Path) -> Store:
    return Store(out, manifest(spec), columns(spec.axes, spec.nominals), axis_types(spec))


def test_a_second_writer_is_refused_naming_the_holders_pid_and_host(spec, tmp_path, baseline):
    out = tmp_path / "store"
    holder = _open(spec, out)
    try:
        with pytest.raises(StoreError) as e:
            sweep.run(spec, out, workers=0, progress=False)
        msg = str(e.value)
        assert f"pid {os.getpid()} on host {socket.gethostname()}" in msg
        assert "in use by another sweep" in msg and "\n" not in msg
        assert not part_files(out)  # the refused writer computed nothing into it
    finally:
        holder.close()
    assert not (out / ".lock").exists()
    assert sweep.run(spec, out, workers=0, progress=False)["computed"] == 6
    _assert_complete(out, baseline)


_HOLD = """
import sys, time
from sasaki import sweep
from sasaki.sweep.point import columns
from sasaki.sweep.run import axis_types, manifest
from sasaki.sweep.store import Store
s = sweep.loads_spec(sys.argv[1])
st = Store(sys.argv[2], manifest(s), columns(s.axes, s.nominals), axis_types(s))
print("holding", flush=True)
time.sleep(600)
"""


def test_the_lock_of_a_killed_writer_does_not_block_the_rerun(spec, tmp_path, baseline):
    out = tmp_path / "store"
    proc = subprocess.Popen([sys.executable, "-c", _HOLD, TEXT, str(out)],
                            stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "holding"
        r = subprocess.run([sys.executable, "-m", "sasaki.cli", "sweep", "--out", str(out),
                            "--workers", "0", "--quiet", str(_write_spec(tmp_path))],
                           capture_output=True, text=True, timeout=120)
        assert r.returncode == 2, r.stderr
        assert len(r.stderr.strip().splitlines()) == 1
        assert f"pid {proc.pid} on host {socket.gethostname()}" in r.stderr
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    assert (out / ".lock").exists()  # left by the killed owner, its flock gone with it
    assert sweep.run(spec, out, workers=0, progress=False)["computed"] == 6
    _assert_complete(out, baseline)


def _write_spec(folder: Path) -> Path:
    path = folder / "spec.toml"
    path.write_text(TEXT)
    return path


# ----------------------------------------------------------------- only indexed parts
def test_the_index_names_every_part_with_its_rows_ids_and_sha256(baseline):
    lines = (baseline / "parts" / "index.jsonl").read_text().splitlines()
    entries = sorted((json.loads(x) for x in lines), key=lambda e: e["part"])
    assert [e["part"] for e in entries] == [p.name for p in part_files(baseline)]
    assert [e["ids"] for e in entries] == [[[0, 1]], [[2, 3]], [[4, 5]]]
    assert all(e["rows"] == 2 for e in entries)
    for e in entries:
        data = (baseline / "parts" / e["part"]).read_bytes()
        assert e["sha256"] == hashlib.sha256(data).hexdigest() and e["bytes"] == len(data)
    assert json.loads((baseline / "manifest.json").read_text())["format"] == 2


@pytest.mark.parametrize("name", ["part-00000000-00000001 (copy).parquet",
                                  "part-00000002-00000003.bak.parquet",
                                  "part-00000000-00000003.parquet"])
def test_a_file_the_store_did_not_index_is_never_read(spec, store, baseline, name, caplog):
    first = part_files(store)[0]
    (store / "parts" / name).write_bytes(first.read_bytes())
    _assert_complete(store, baseline)
    stats, said = _rerun(spec, store, caplog)
    assert stats["computed"] == 0
    _assert_complete(store, baseline)
    if name == "part-00000000-00000003.parquet":  # named as the store names parts
        assert (store / "parts" / "unindexed" / name).is_file() and len(said) == 1
        assert name in said[0]
    else:  # the user's file stays where it is
        assert (store / "parts" / name).is_file() and not said


def test_a_part_written_but_not_indexed_is_recomputed(spec, store, baseline, caplog):
    index = store / "parts" / "index.jsonl"
    text = index.read_text()
    last = json.loads(text.splitlines()[-1])
    index.write_text(text[: text.rindex("{") + 20])  # killed while appending the last line
    kept = sorted(set(range(6)) - set(range(last["ids"][0][0], last["ids"][0][1] + 1)))
    assert list(sweep.load(store)["point_id"]) == kept
    stats, said = _rerun(spec, store, caplog)
    assert stats["computed"] == 2 and len(said) == 1 and "not in the index" in said[0]
    assert (store / "parts" / "unindexed" / last["part"]).is_file()
    _assert_complete(store, baseline)


def test_overlapping_indexed_parts_are_damage_and_each_point_is_kept_once(spec, store,
                                                                          baseline, caplog):
    parts = store / "parts"
    entries = sorted((json.loads(x) for x in (parts / "index.jsonl").read_text().splitlines()),
                     key=lambda e: e["part"])
    # a part of another batch size over the first two: points 0-3 in one file
    import pyarrow as pa
    import pyarrow.parquet as pq

    both = pa.concat_tables([pq.read_table(parts / e["part"]) for e in entries[:2]])
    pq.write_table(both, parts / "part-00000000-00000003.parquet")
    data = (parts / "part-00000000-00000003.parquet").read_bytes()
    with open(parts / "index.jsonl", "a") as f:
        f.write(json.dumps({"part": "part-00000000-00000003.parquet", "rows": 4,
                            "ids": [[0, 3]], "bytes": len(data),
                            "sha256": hashlib.sha256(data).hexdigest()}) + "\n")
    with pytest.raises(StoreError, match=r"part-00000000-00000003.parquet: repeats points of "
                                         r"part-00000000-00000001.parquet, part-00000002"):
        sweep.load(store)
    stats, said = _rerun(spec, store, caplog)
    assert stats["computed"] == 0 and len(said) == 1 and "repeats points" in said[0]
    _assert_complete(store, baseline)


# ----------------------------------------------------------------- damage
DAMAGE = {"truncated": truncate, "garbage": garbage, "flipped": flip_data_byte,
          "missing": Path.unlink}


@pytest.mark.parametrize("how", list(DAMAGE))
def test_a_damaged_part_is_named_by_load_then_set_aside_and_recomputed(spec, store, baseline,
                                                                      how, caplog):
    victim = part_files(store)[1]
    DAMAGE[how](victim)
    with pytest.raises(StoreError) as e:
        sweep.load(store)
    assert victim.name in str(e.value) and "\n" not in str(e.value)
    assert e.type is StoreError  # the store's own error, never pyarrow's
    stats, said = _rerun(spec, store, caplog)
    assert stats["computed"] == 2
    assert len(said) == 1 and victim.name in said[0] and "2 point(s)" in said[0]
    if how != "missing":
        assert (store / "parts" / "damaged" / victim.name).is_file()
    _assert_complete(store, baseline)
    again, said = _rerun(spec, store, caplog)
    assert again["computed"] == 0 and not said


def test_force_on_a_damaged_store_of_the_same_sweep_exits_0_complete(store, baseline, tmp_path,
                                                                     capsys):
    truncate(part_files(store)[0])
    code = main(["sweep", str(_write_spec(tmp_path)), "--out", str(store), "--workers", "0",
                 "--quiet", "--force"])
    assert code == 0, capsys.readouterr().err
    _assert_complete(store, baseline)


SHA = "its sha256 differs from the index (the file changed after it was written)"


def test_verify_lists_each_problem_and_exits_0_1_or_2(store, tmp_path, capsys):
    assert main(["sweep", "--verify", str(store)]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    assert out == [f"{store}: intact; 3 part(s) hold 6 of 6 points, 0 file(s) ignored"]
    victims = part_files(store)
    indexed = victims[0].stat().st_size  # the size the index records
    truncate(victims[0])
    flip_data_byte(victims[2])
    (store / "parts" / "notes.txt").write_text("mine")
    before = sorted(p.name for p in (store / "parts").iterdir())
    assert main(["sweep", "--verify", str(store)]) == 1
    out = capsys.readouterr().out.strip().splitlines()
    assert [x.split(":")[0] for x in out[:-1]] == ["damaged", "damaged", "ignored"]
    named = {x.split("/")[-1] for x in out[:2]}
    size = victims[0].stat().st_size
    assert named == {f"{victims[0].name}: {size} bytes, not the {indexed} indexed (cut short "
                     "or replaced)", f"{victims[2].name}: {SHA}"}
    assert out[2] == f"ignored: {store / 'parts' / 'notes.txt'} (not a part of this store)"
    assert out[-1].startswith(f"{store}: damaged, 2 problem(s)")
    assert "1 part(s) hold 2 of 6 points, 1 file(s) ignored" in out[-1]
    assert sorted(p.name for p in (store / "parts").iterdir()) == before  # nothing moved
    (tmp_path / "empty").mkdir()
    assert main(["sweep", "--verify", str(tmp_path / "empty")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not a sweep result directory" in err[0]


# ----------------------------------------------------------------- manifests
MANIFESTS = {
    "list": ("[1, 2]", "holds a JSON list, not a sweep manifest"),
    "string": ('"results"', "holds a JSON string, not a sweep manifest"),
    "garbage": ("{not json", "is not JSON ("),
    "foreign": ('{"name": "my-tool", "version": 3}',
                "is not a sasaki sweep manifest (a JSON object with keys: name, version)"),
}


@pytest.mark.parametrize("kind", list(MANIFESTS))
def test_a_manifest_that_is_not_a_sweeps_is_one_line_and_force_replaces_only_store_files(
        tmp_path, kind, capsys):
    text, said = MANIFESTS[kind]
    out = tmp_path / "dir"
    (out / "parts").mkdir(parents=True)
    (out / "manifest.json").write_text(text)
    (out / "data.csv").write_text("the user's")
    (out / "parts" / "notes.txt").write_text("the user's")
    spec = _write_spec(tmp_path)
    cmd = ["sweep", str(spec), "--out", str(out), "--workers", "0", "--quiet"]
    assert main(cmd) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and said in err[0] and "manifest.json" in err[0]
    assert "--force" in err[0] and "another sweep" not in err[0]
    assert not (out / ".lock").exists()  # a refusal leaves nothing behind
    assert main([*cmd, "--force"]) == 0, capsys.readouterr().err
    assert len(sweep.load(out)) == 6
    assert (out / "data.csv").read_text() == (out / "parts" / "notes.txt").read_text()


def test_a_store_of_format_1_is_refused_with_the_force_hint(spec, store, baseline, tmp_path):
    # the reference layout: a manifest of format 1, parts and no index
    (store / "parts" / "index.jsonl").unlink(missing_ok=True)
    m = json.loads((store / "manifest.json").read_text())
    (store / "manifest.json").write_text(json.dumps({**m, "format": 1}))
    for call in (lambda: sweep.load(store),
                 lambda: sweep.run(spec, store, workers=0, progress=False)):
        with pytest.raises(StoreError, match="store format 1 .*rerun it with --force"):
            call()
    assert sweep.run(spec, store, workers=0, progress=False, force=True)["computed"] == 6
    _assert_complete(store, baseline)


@pytest.mark.parametrize("where", ["under a file", "in /proc"])
def test_an_unwritable_out_is_bad_input_in_one_line(tmp_path, capsys, where):
    (tmp_path / "file").write_text("")
    if where == "in /proc" and not Path("/proc/self").is_dir():
        pytest.skip("no /proc here")
    out, said = {"under a file": (tmp_path / "file" / "d", "which is not a directory"),
                 # a place no one can create a directory in, not even root
                 "in /proc": (Path("/proc/sasaki-sweep-store/d"), "cannot create")}[where]
    code = main(["sweep", str(_write_spec(tmp_path)), "--out", str(out), "--workers", "0",
                 "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and said in err[0] and str(out) in err[0]
    assert err[0].startswith("sasaki sweep: ")


def test_a_writer_never_stores_a_point_twice(spec, tmp_path):
    with _open(spec, tmp_path / "s") as st:
        st.write([{"point_id": 0, "status": "ok"}, {"point_id": 1, "status": "ok"}])
        with pytest.raises(StoreError, match=r"already holds point\(s\) \[1\]"):
            st.write([{"point_id": 1, "status": "ok"}, {"point_id": 2, "status": "ok"}])
        assert st.done() == {0, 1}
    assert list(sweep.load(tmp_path / "s")["point_id"]) == [0, 1]
