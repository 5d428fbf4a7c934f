"""The resumable result store of a sweep: Parquet parts, their index, a manifest and a lock.

``DIR/manifest.json``
    Written first: ``format`` (:data:`FORMAT`), the spec's ``fingerprint`` and
    normalised ``spec``, the ``sasaki`` version, the ``generated`` code digest
    (sha256 of ``generated/manifest.json``'s output digests), the
    ``tolerances`` and the number of ``points``.
``DIR/parts/part-<first>-<last>.parquet``
    One per finished batch of points (pyarrow), each written atomically
    (:func:`sasaki.fileio.write_via`), all with the same schema
    (:func:`sasaki.sweep.point.columns`).
``DIR/parts/index.jsonl``
    The parts this store wrote, one JSON line each, appended and fsynced
    after the part's atomic write: ``part`` (its file name), ``rows``, its
    point ids as inclusive runs ``ids`` (``[[0, 63]]``), its size ``bytes``
    and the ``sha256`` of its bytes.  Only the parts named here are ever
    read: anything else in ``parts/`` (a copy, a backup) is ignored.
``DIR/.lock``
    An advisory lock (``flock``) held by the one process writing the store,
    with its pid, host and start time in the file, so that a second writer
    is refused with a message naming them.  The kernel releases the lock when
    its owner dies (``kill -9`` too), so a stale file never blocks a rerun;
    the owner removes it on exit.  Readers (:func:`load`, :func:`verify`) take
    no lock: a part is complete before the index names it.

A point is done when an indexed part holds its row, and no point is ever in
two indexed parts (a writer refuses a point it holds already); rerunning
computes only the others.  A run killed at any moment and rerun gives every
point exactly once:

* killed while writing a part: the temporary (``parts/.part-*``) is removed
  on resume;
* killed between the part's rename and its index line: the part is not in
  the index, so it is *ignored and its points are recomputed*; on resume it
  is moved to ``parts/unindexed/`` (never read again), and a torn last index
  line is dropped.

On resume every indexed part is checked against its sha256.  A part that is
missing, changed (truncated, garbage, one flipped byte), repeats points of
an earlier part or names points outside the sweep is damaged: it is moved to
``parts/damaged/``, its index line dropped and its points recomputed, all
reported in one ``sasaki`` log line.  :func:`load` checks the same and
raises :class:`StoreError` naming the file, and :func:`verify` (``sasaki
sweep --verify DIR``) lists every problem without computing anything.

A store written when the natural quintic's nominal was named
``quintic_tension`` (:data:`sasaki.scenario.RENAMED_NOMINALS`) is read by
:func:`load` under today's names (its ``quintic_tension.<what>`` columns as
``natural_quintic_tension.<what>``, with a
:class:`sasaki.errors.SasakiDeprecationWarning`), so ``sasaki sweep plot``
draws it; resuming it is refused as another spec, the message naming the
rename and ``--force``.

A store whose manifest differs (another spec, version or generated code) is
refused unless ``force``.  So is a directory whose ``manifest.json`` is not a
sweep's (not JSON, not a JSON object, or an object of some other program),
and a store of store format 1 (written before the part index): it cannot
prove which of its files are parts, so it is recomputed with ``--force``.
``force`` removes only what a store owns (``manifest.json``, the parts, the
index, the moved-aside parts), never other files in the directory.
"""
from __future__ import annotations

import dataclasses
import fcntl
import hashlib
import json
import logging
import os
import re
import socket
import time
import warnings
from collections import Counter
from pathlib import Path
from typing import Any

from ..errors import SasakiDeprecationWarning, SasakiError
from ..fileio import write_text, write_via
from ..scenario_schema import RENAMED_NOMINALS

__all__ = ["StoreError", "Store", "load", "verify", "Verdict", "generated_digest", "MANIFEST",
           "FORMAT"]

log = logging.getLogger("sasaki")

MANIFEST = "manifest.json"
#: the store format this module writes (1: no part index, before the lock)
FORMAT = 2
_PARTS = "parts"
_INDEX = "index.jsonl"
_LOCK = ".lock"
_DAMAGED = "damaged"
_UNINDEXED = "unindexed"
#: the only file names a part can have
_PART_NAME = re.compile(r"part-\d{8}-\d{8}\.parquet")
#: what makes a JSON object a sweep manifest (of any format)
_MANIFEST_KEYS = ("format", "fingerprint", "spec")
_OWNED = f"only {MANIFEST}, {_PARTS}/ and {_LOCK} are removed"


class StoreError(SasakiError, RuntimeError):
    """A result directory that cannot take this sweep, or is damaged (the message says why)."""


def generated_digest() -> str:
    """sha256 of the output digests in ``generated/manifest.json`` (the generated code)."""
    from importlib import resources

    doc = json.loads(resources.files("sasaki.generated").joinpath("manifest.json").read_text())
    text = json.dumps(doc["outputs"], sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def _arrow_schema(cols: dict[str, str], axis_types: dict[str, str]):
    import pyarrow as pa

    kinds = {"float": pa.float64(), "int": pa.int64(), "str": pa.string()}
    return pa.schema([(c, kinds[axis_types.get(c, "float") if t == "axis" else t])
                      for c, t in cols.items()])


# ----------------------------------------------------------------- the lock
class _Lock:
    """``flock`` on ``DIR/.lock``, the file holding the owner's pid, host and start time."""

    def __init__(self, path: Path):
        self.path = path
        self.fd: int | None = None

    def acquire(self, store: Path) -> None:
        """Take the lock, or raise :class:`StoreError` naming its holder."""
        for _ in range(100):
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o666)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = _holder(fd)
                os.close(fd)
                raise StoreError(f"{store} is in use by another sweep ({holder}); wait for it "
                                 "to finish, or choose another --out") from None
            except OSError as e:
                os.close(fd)
                raise StoreError(f"cannot lock {self.path} ({e.strerror or e})") from None
            # the previous owner may have removed the file between our open and flock:
            # then the lock is on a name no one else sees, so take it again
            try:
                same = os.stat(self.path).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
            if same:
                info = {"pid": os.getpid(), "host": socket.gethostname(),
                        "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
                os.ftruncate(fd, 0)
                os.pwrite(fd, (json.dumps(info) + "\n").encode(), 0)
                self.fd = fd
                return
            os.close(fd)
        raise StoreError(f"cannot lock {self.path}: it keeps being replaced")  # pragma: no cover

    def release(self) -> None:
        if self.fd is None:
            return
        # removed while still held, so no one can lock the name we are leaving
        self.path.unlink(missing_ok=True)
        os.close(self.fd)
        self.fd = None


def _holder(fd: int) -> str:
    """"pid N on host H, since T" from a held lock file (its owner may still be writing it)."""
    for _ in range(50):
        try:
            info = json.loads(os.pread(fd, 4096, 0).decode())
            return f"pid {info['pid']} on host {info['host']}, since {info['started']}"
        except (ValueError, KeyError, TypeError):
            time.sleep(0.01)
    return "its pid and host are not recorded"


# ----------------------------------------------------------------- the manifest
def _json_kind(doc: Any) -> str:
    kinds = ((bool, "boolean"), (str, "string"), (list, "list"), (int, "number"),
             (float, "number"))
    return next((name for t, name in kinds if isinstance(doc, t)), "null")


def _manifest_state(path: Path) -> tuple[dict | None, str | None]:
    """``(manifest, None)`` for a sweep manifest, ``(None, None)`` if there is no file,
    ``(None, what was found)`` for anything else."""
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        return None, None
    except (OSError, UnicodeDecodeError) as e:
        return None, f"cannot be read ({getattr(e, 'strerror', None) or e})"
    try:
        doc = json.loads(text)
    except ValueError as e:
        return None, f"is not JSON ({e})"
    if not isinstance(doc, dict):
        return None, f"holds a JSON {_json_kind(doc)}, not a sweep manifest"
    if not all(k in doc for k in _MANIFEST_KEYS):
        keys = ", ".join(sorted(map(str, doc))[:6]) or "none"
        return None, f"is not a sasaki sweep manifest (a JSON object with keys: {keys})"
    return doc, None


def _format_message(out: Path, fmt: Any) -> str:
    if isinstance(fmt, int) and fmt < FORMAT:
        return (f"{out} holds a sweep in store format {fmt} (an older sasaki's, without a "
                "part index); rerun it with --force to recompute its results")
    return (f"{out} holds a sweep in store format {fmt!r}, which this sasaki (format "
            f"{FORMAT}) cannot read; use the sasaki that wrote it, or --force to replace it")


def _our_manifest(out: Path) -> dict:
    """The manifest of the store ``out``, or :class:`StoreError` if it is not one."""
    doc, why = _manifest_state(out / MANIFEST)
    if why is not None:
        raise StoreError(f"{out / MANIFEST} {why}: not a sweep result directory")
    if doc is None:
        raise StoreError(f"{out} has no {MANIFEST}: not a sweep result directory")
    if doc["format"] != FORMAT:
        raise StoreError(_format_message(out, doc["format"]))
    return doc


def _difference(old: dict, new: dict) -> str:
    keys = [k for k in ("format", "fingerprint", "sasaki", "generated", "tolerances")
            if old.get(k) != new.get(k)]
    names = {"fingerprint": "a different spec", "sasaki": "another sasaki version",
             "generated": "other generated code", "tolerances": "other tolerances",
             "format": "another store format"}
    what = ", ".join(names[k] for k in keys) or "a different manifest"
    old_names = _old_nominals(old)
    if old_names:
        what += (f": it names the nominal(s) {old_names} by their old name(s), now "
                 f"{[RENAMED_NOMINALS[n] for n in old_names]}")
    return what


def _old_nominals(manifest: dict) -> list[str]:
    """The nominals a store's spec names by an old name (:data:`RENAMED_NOMINALS`)."""
    spec = manifest.get("spec")
    noms = spec.get("nominals") if isinstance(spec, dict) else None
    return [n for n in noms if n in RENAMED_NOMINALS] if isinstance(noms, list) else []


def _current_names(df: Any, manifest: dict, out: Path) -> tuple[Any, dict]:
    """``df`` and ``manifest`` with an old store's nominal names read as today's: the
    columns ``<old>.<what>`` renamed ``<new>.<what>``, the spec's nominals and its base
    scenario's trajectories renamed (a copy; the fingerprint is the file's)."""
    old = _old_nominals(manifest)
    if not old:
        return df, manifest
    new = {n: RENAMED_NOMINALS[n] for n in old}
    warnings.warn(
        f"{out} names the nominal(s) {old} by their old name(s): read as "
        f"{list(new.values())}; rerun the sweep into a new --out (or with --force) to "
        "store the new names", SasakiDeprecationWarning, stacklevel=3)
    df = df.rename(columns={c: new[c.split(".", 1)[0]] + "." + c.split(".", 1)[1]
                            for c in df.columns if c.split(".", 1)[0] in new and "." in c})
    manifest = json.loads(json.dumps(manifest))
    spec = manifest["spec"]
    spec["nominals"] = [new.get(n, n) for n in spec["nominals"]]
    trajectories = spec.get("base", {}).get("nominal", {}).get("trajectories")
    if isinstance(trajectories, list):
        spec["base"]["nominal"]["trajectories"] = [new.get(n, n) for n in trajectories]
    return df, manifest


# ----------------------------------------------------------------- the part index
@dataclasses.dataclass
class _Entry:
    """One line of the part index."""

    part: str
    rows: int
    ids: list[int]
    size: int
    sha256: str


def _runs(ids: list[int]) -> list[list[int]]:
    """Sorted ids as inclusive runs ``[[first, last], ...]``."""
    runs: list[list[int]] = []
    for i in ids:
        if runs and i == runs[-1][1] + 1:
            runs[-1][1] = i
        else:
            runs.append([i, i])
    return runs


def _parse_entry(raw: bytes) -> _Entry | None:
    """The entry of an index line, or None if it is not one."""
    try:
        doc = json.loads(raw)
        part, rows, runs, size, sha = (doc[k] for k in ("part", "rows", "ids", "bytes", "sha256"))
        ids = [i for a, b in runs for i in range(a, b + 1)]
    except (ValueError, KeyError, TypeError):
        return None
    if (not isinstance(part, str) or not _PART_NAME.fullmatch(part) or rows != len(ids)
            or not isinstance(size, int) or not isinstance(sha, str)
            or not re.fullmatch(r"[0-9a-f]{64}", sha)
            or not all(isinstance(i, int) and i >= 0 for i in ids)):
        return None
    return _Entry(part, rows, ids, size, sha)


def _entry_line(part: str, ids: list[int], size: int, sha: str) -> str:
    doc = {"part": part, "rows": len(ids), "ids": _runs(ids), "bytes": size, "sha256": sha}
    return json.dumps(doc, separators=(",", ":")) + "\n"


@dataclasses.dataclass
class _Problem:
    """A damaged part (or index line): which file, why, the file to move aside."""

    path: Path
    why: str
    entry: _Entry | None = None
    move: bool = True

    @property
    def text(self) -> str:
        return f"{self.path}: {self.why}"


@dataclasses.dataclass
class _Scan:
    """What a store's ``parts/`` holds, checked against its index."""

    good: list[_Entry]
    problems: list[_Problem]
    unindexed: list[str]  # named like a part, not in the index
    strays: list[str]     # any other file
    torn: bool            # the index's last line is incomplete
    tables: list = dataclasses.field(default_factory=list)


def _read_index(parts: Path) -> tuple[list[_Entry | None], bool]:
    """The index's lines (None: not an entry) and whether the last one is incomplete."""
    try:
        data = (parts / _INDEX).read_bytes()
    except FileNotFoundError:
        return [], False
    except OSError as e:
        raise StoreError(f"{parts / _INDEX} cannot be read ({e.strerror or e})") from None
    lines = data.split(b"\n")
    tail = lines.pop()  # b"" when the file ends with a newline
    return [_parse_entry(raw) for raw in lines], tail != b""


def _check_part(parts: Path, e: _Entry, read: bool, points: int) -> tuple[str | None, Any]:
    """Why the indexed part ``e`` is damaged (None if it is not), and its table if ``read``."""
    try:
        data = (parts / e.part).read_bytes()
    except FileNotFoundError:
        return "missing", None
    except OSError as err:
        return f"cannot be read ({err.strerror or err})", None
    if len(data) != e.size:
        return f"{len(data)} bytes, not the {e.size} indexed (cut short or replaced)", None
    if hashlib.sha256(data).hexdigest() != e.sha256:
        return "its sha256 differs from the index (the file changed after it was written)", None
    if e.ids[-1] >= points:
        return f"holds point ids beyond the sweep's {points} points", None
    if not read:
        return None, None
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        # one thread: a small part gains nothing from more, and pyarrow 26 sometimes aborts
        # the interpreter at exit ("terminate called") after threaded reads of a buffer
        table = pq.read_table(pa.BufferReader(data), use_threads=False)
        ids = sorted(table.column("point_id").to_pylist())
    except (pa.ArrowException, OSError, KeyError) as err:
        return f"not a readable part ({type(err).__name__}: {err})", None
    if ids != e.ids:
        return "holds other points than its index line", None
    return None, table


def _scan(out: Path, points: int, read: bool = False) -> _Scan:
    """Check every part of the store ``out`` against its index (``read``: parse them too)."""
    parts = out / _PARTS
    lines, torn = _read_index(parts)
    scan = _Scan([], [], [], [], torn)
    owner: dict[int, str] = {}
    listed: set[str] = set()
    for k, e in enumerate(lines, 1):
        if e is None:
            scan.problems.append(_Problem(parts / _INDEX, f"line {k} is not a part entry"))
            continue
        if e.part in listed:  # the file belongs to the earlier line
            scan.problems.append(_Problem(parts / e.part, "indexed twice", e, move=False))
            continue
        listed.add(e.part)
        why, table = _check_part(parts, e, read, points)
        repeats = sorted({owner[i] for i in e.ids if i in owner})
        if why is None and repeats:
            why = f"repeats points of {', '.join(repeats)}"
        if why is not None:
            scan.problems.append(_Problem(parts / e.part, why, e))
            continue
        owner.update(dict.fromkeys(e.ids, e.part))
        scan.good.append(e)
        if table is not None:
            scan.tables.append(table)
    for p in sorted(parts.iterdir()) if parts.is_dir() else ():
        if p.name in listed or p.name == _INDEX or p.is_dir():
            continue
        (scan.unindexed if _PART_NAME.fullmatch(p.name) else scan.strays).append(p.name)
    return scan


def _move_aside(path: Path, folder: Path) -> Path:
    """Move ``path`` into ``folder`` under a name not taken there."""
    folder.mkdir(exist_ok=True)
    target, k = folder / path.name, 0
    while target.exists():
        k += 1
        target = folder / f"{path.stem}.{k}{path.suffix}"
    os.replace(path, target)
    return target


def _recovery_line(parts: Path, scan: _Scan, done: set[int]) -> str:
    """The one log line of a resume that set parts aside."""
    said = []
    if scan.problems:
        said.append(f"{len(scan.problems)} damaged part(s) moved to {parts / _DAMAGED} "
                    f"({'; '.join(f'{p.path.name}: {p.why}' for p in scan.problems)})")
    if scan.unindexed:
        said.append(f"{len(scan.unindexed)} part(s) not in the index (a writer stopped before "
                    f"indexing them) moved to {parts / _UNINDEXED} ({', '.join(scan.unindexed)})")
    lost = {i for p in scan.problems if p.entry for i in p.entry.ids} - done
    again = ([f"{len(lost)} point(s) of damaged parts"] if lost else []) + (
        ["the points of unindexed parts"] if scan.unindexed else [])
    return (f"sweep store {parts.parent}: {'; '.join(said)}; "
            + (f"{' and '.join(again)} are recomputed" if again else "no point was lost"))


def _has_results(parts: Path) -> bool:
    return parts.is_dir() and any(parts.iterdir())


def _wipe(out: Path) -> None:
    """Remove what a store owns in ``out`` (its manifest, parts and index), nothing else."""
    (out / MANIFEST).unlink(missing_ok=True)
    parts = out / _PARTS
    for folder in (parts / _DAMAGED, parts / _UNINDEXED, parts):
        if not folder.is_dir():
            continue
        for p in folder.iterdir():
            if p.is_file() and (p.suffix == ".parquet" or p.name == _INDEX
                                or p.name.startswith(".part-")):
                p.unlink()
        if folder != parts and not any(folder.iterdir()):
            folder.rmdir()


# ----------------------------------------------------------------- the writer
class Store:
    """The result directory of one sweep, open for writing (see the module doc).

    Holds the directory's lock from construction to :meth:`close` (or the end of
    a ``with`` block).

    Parameters
    ----------
    out : path
    manifest : dict
        What this sweep's manifest must be.
    columns : dict of str -> str
        Column -> type name (:func:`sasaki.sweep.point.columns`).
    axis_types : dict of str -> str
        Axis -> ``"float"`` or ``"str"``.
    force : bool
        Replace a store of another sweep (or a manifest that is not a sweep's)
        instead of refusing it.

    Raises
    ------
    sasaki.experiment.OutputPathError
        ``out`` cannot be a directory sasaki writes into.
    StoreError
        Another process writes ``out``, or it holds something else (and not ``force``).
    """

    def __init__(self, out: str | Path, manifest: dict, columns: dict[str, str],
                 axis_types: dict[str, str], force: bool = False):
        from ..experiment import prepare_out_dir

        self.out = prepare_out_dir(out)
        self.parts = self.out / _PARTS
        self.schema = _arrow_schema(columns, axis_types)
        self._points = int(manifest["points"])
        self._lock = _Lock(self.out / _LOCK)
        self._lock.acquire(self.out)
        try:
            self._claim(manifest, force)
            self._done = self._recover()
        except BaseException:
            self._lock.release()
            raise

    def __enter__(self) -> Store:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Release the directory's lock (the store can then be written by another process)."""
        self._lock.release()

    def _claim(self, manifest: dict, force: bool) -> None:
        """Resume the store if its manifest is ``manifest``; else start it, or refuse."""
        path = self.out / MANIFEST
        old, why = _manifest_state(path)
        if old == manifest:
            return
        if not force:
            if why is not None:
                raise StoreError(f"{path} {why}; choose another --out, or --force to replace "
                                 f"it ({_OWNED})")
            if old is not None and old.get("format") != FORMAT:
                raise StoreError(_format_message(self.out, old.get("format")))
            if old is not None:
                raise StoreError(f"{self.out} holds another sweep ({_difference(old, manifest)})"
                                 "; choose another --out, or --force to replace its results")
            if _has_results(self.parts):
                raise StoreError(f"{self.out} has result parts but no {MANIFEST}; "
                                 "use --force to replace them")
        _wipe(self.out)
        write_text(path, json.dumps(manifest, indent=2, sort_keys=True) + "\n")

    def _recover(self) -> set[int]:
        """Check the parts against the index, set the damaged and unindexed ones aside
        (one log line), and return the ids of the points stored."""
        self.parts.mkdir(exist_ok=True)
        scan = _scan(self.out, self._points)
        for pr in scan.problems:
            if pr.move and pr.entry is not None and (self.parts / pr.entry.part).exists():
                _move_aside(self.parts / pr.entry.part, self.parts / _DAMAGED)
        for name in scan.unindexed:
            _move_aside(self.parts / name, self.parts / _UNINDEXED)
        if scan.problems or scan.torn or not (self.parts / _INDEX).exists():
            write_text(self.parts / _INDEX,
                       "".join(_entry_line(e.part, e.ids, e.size, e.sha256) for e in scan.good))
        # temporaries of a killed writer (never a part: the rename did not happen)
        for p in self.parts.glob(".part-*"):
            p.unlink(missing_ok=True)
        done = {i for e in scan.good for i in e.ids}
        if scan.problems or scan.unindexed:
            log.warning("%s", _recovery_line(self.parts, scan, done))
        return done

    def done(self) -> set[int]:
        """Point ids with a row in an indexed, intact part."""
        return set(self._done)

    def write(self, rows: list[dict[str, Any]]) -> Path:
        """One part holding ``rows`` (missing columns null), written atomically, then indexed.

        Raises :class:`StoreError` for a point the store holds already.
        """
        import pyarrow as pa
        import pyarrow.parquet as pq

        if self._lock.fd is None:
            raise StoreError(f"the store {self.out} is closed")
        ids = sorted(r["point_id"] for r in rows)
        again = sorted(self._done.intersection(ids)) or sorted(
            i for i, k in Counter(ids).items() if k > 1)
        if again:
            raise StoreError(f"{self.out} already holds point(s) {again[:5]}")
        table = pa.Table.from_pylist([{c: r.get(c) for c in self.schema.names} for r in rows],
                                     schema=self.schema)
        path = self.parts / f"part-{ids[0]:08d}-{ids[-1]:08d}.parquet"
        if path.exists():  # only the store names parts, and an unindexed one was moved aside
            raise StoreError(f"{path} exists already")
        written: list[bytes] = []

        def write_part(tmp: Path) -> None:
            pq.write_table(table, tmp)
            written.append(tmp.read_bytes())

        write_via(path, write_part)
        data = written[0]
        self._append(_entry_line(path.name, ids, len(data), hashlib.sha256(data).hexdigest()))
        self._done.update(ids)
        return path

    def _append(self, line: str) -> None:
        """Append ``line`` to the index and fsync it; a failed append leaves no torn line."""
        fd = os.open(self.parts / _INDEX, os.O_WRONLY | os.O_APPEND)
        try:
            size = os.fstat(fd).st_size
            try:
                data = line.encode()
                while data:
                    data = data[os.write(fd, data):]
                os.fsync(fd)
            except OSError:
                os.ftruncate(fd, size)
                raise
        finally:
            os.close(fd)


# ----------------------------------------------------------------- readers
def load(out: str | Path):
    """The results of the sweep in ``out`` as a pandas DataFrame.

    One row per finished point, sorted by ``point_id``; ``df.attrs["manifest"]``
    is the manifest.  Only the parts in the store's index are read, each
    checked against its sha256.  A store that names a nominal by its old name
    is read under the new one (columns and ``df.attrs["manifest"]["spec"]``;
    see the module doc).

    Warns
    -----
    SasakiDeprecationWarning
        The store names a nominal by its old name (``quintic_tension``).

    Raises
    ------
    StoreError
        ``out`` is not a sweep store (of this format), or a part is damaged
        (the message names it; rerunning the sweep recomputes its points).
    """
    import pandas as pd

    out = Path(out)
    manifest = _our_manifest(out)
    scan = _scan(out, int(manifest["points"]), read=True)
    if scan.problems:
        more = f" (and {len(scan.problems) - 1} more problem(s))" if len(scan.problems) > 1 else ""
        raise StoreError(f"damaged sweep store: {scan.problems[0].text}{more}; rerun the sweep "
                         f"to recompute its points (sasaki sweep --verify {out} lists them)")
    if scan.tables:
        import pyarrow as pa

        df = pa.concat_tables(scan.tables).to_pandas()
        df = df.sort_values("point_id", kind="stable").reset_index(drop=True)
    else:
        df = pd.DataFrame()
    df, manifest = _current_names(df, manifest, out)
    df.attrs["manifest"] = manifest
    return df


@dataclasses.dataclass
class Verdict:
    """What :func:`verify` found.

    Attributes
    ----------
    lines : list of str
        One line per problem (``damaged: ...``) or ignored file (``ignored: ...``).
    summary : str
        One line: parts, points stored, problems.
    damaged : bool
        Whether a part or index line is damaged (a rerun recomputes its points).
    """

    lines: list[str]
    summary: str
    damaged: bool


def verify(out: str | Path) -> Verdict:
    """Check the store ``out`` without computing anything (``sasaki sweep --verify``).

    Raises
    ------
    StoreError
        ``out`` is not a sweep store of this format.
    """
    out = Path(out)
    manifest = _our_manifest(out)
    points = int(manifest["points"])
    scan = _scan(out, points, read=True)
    parts = out / _PARTS
    lines = [f"damaged: {p.text}" for p in scan.problems]
    lines += [f"ignored: {parts / n} (named like a part but not in the index: a writer stopped "
              "before indexing it; its points are not counted)" for n in scan.unindexed]
    lines += [f"ignored: {parts / n} (not a part of this store)" for n in scan.strays]
    if scan.torn:
        lines.append(f"ignored: the last line of {parts / _INDEX} (incomplete: a writer "
                     "stopped while indexing)")
    stored = sum(e.rows for e in scan.good)
    state = (f"damaged, {len(scan.problems)} problem(s); a rerun recomputes their points"
             if scan.problems else "intact")
    summary = (f"{out}: {state}; {len(scan.good)} part(s) hold {stored} of {points} points, "
               f"{len(lines) - len(scan.problems)} file(s) ignored")
    return Verdict(lines, summary, bool(scan.problems))
