"""The resumable result store of a sweep: Parquet parts and a manifest in one directory.

``DIR/manifest.json``
    Written first: ``format``, the spec's ``fingerprint`` and normalised
    ``spec``, the ``sasaki`` version, the ``generated`` code digest (sha256
    of ``generated/manifest.json``'s output digests), the ``tolerances`` and
    the number of ``points``.
``DIR/parts/part-<first>-<last>.parquet``
    One per finished batch of points (pyarrow), each written atomically
    (:func:`sasaki.fileio.write_via`), all with the same schema
    (:func:`sasaki.sweep.point.columns`).

A point is done when a part holds its row; rerunning computes only the
others.  Because a part appears whole or not at all, a run killed at any
moment (``kill -9``) and rerun gives every point exactly once.  A store
whose manifest differs (another spec, version or generated code) is
refused unless ``force``, which empties it first.
"""
from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

from ..fileio import write_text, write_via

__all__ = ["StoreError", "Store", "load", "generated_digest", "MANIFEST"]

MANIFEST = "manifest.json"
_FORMAT = 1
_PARTS = "parts"


class StoreError(RuntimeError):
    """A result directory that cannot take this sweep (the message says why)."""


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


class Store:
    """The result directory of one sweep (see the module doc).

    Parameters
    ----------
    out : path
    manifest : dict
        What this sweep's manifest must be.
    columns : dict of str -> str
        Column -> type name (:func:`sasaki.sweep.point.columns`).
    force : bool
        Replace a store of another sweep instead of refusing it.
    """

    def __init__(self, out: str | Path, manifest: dict, columns: dict[str, str],
                 axis_types: dict[str, str], force: bool = False):
        self.out = Path(out)
        self.parts = self.out / _PARTS
        self.schema = _arrow_schema(columns, axis_types)
        self._open(manifest, force)

    def _open(self, manifest: dict, force: bool) -> None:
        if self.out.exists() and not self.out.is_dir():
            raise StoreError(f"{self.out} exists and is not a directory")
        path = self.out / MANIFEST
        old = _read_manifest(path)
        if old is not None and old != manifest and not force:
            raise StoreError(f"{self.out} holds another sweep ({_difference(old, manifest)}); "
                             "choose another --out, or --force to replace its results")
        if old is None and self.parts.is_dir() and any(self.parts.iterdir()) and not force:
            raise StoreError(f"{self.out} has result parts but no {MANIFEST}; "
                             "use --force to replace them")
        if old != manifest:
            for p in self.parts.glob("*.parquet") if self.parts.is_dir() else ():
                p.unlink()
            write_text(path, json.dumps(manifest, indent=2, sort_keys=True) + "\n")
        self.parts.mkdir(parents=True, exist_ok=True)
        # temporaries of a killed writer (never a part: the rename did not happen)
        for p in self.parts.glob(".part-*"):
            p.unlink(missing_ok=True)

    def done(self) -> set[int]:
        """Point ids with a row in a part."""
        import pyarrow.parquet as pq

        ids: set[int] = set()
        for p in sorted(self.parts.glob("part-*.parquet")):
            ids.update(pq.read_table(p, columns=["point_id"]).column(0).to_pylist())
        return ids

    def write(self, rows: list[dict[str, Any]]) -> Path:
        """One part holding ``rows`` (missing columns null), written atomically."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        ids = [r["point_id"] for r in rows]
        table = pa.Table.from_pylist([{c: r.get(c) for c in self.schema.names} for r in rows],
                                     schema=self.schema)
        path = self.parts / f"part-{min(ids):08d}-{max(ids):08d}.parquet"
        return write_via(path, lambda tmp: pq.write_table(table, tmp))


def _read_manifest(path: Path) -> dict | None:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        return None
    except (OSError, ValueError) as e:
        raise StoreError(f"{path} is unreadable ({e}); use --force to replace it") from None


def _difference(old: dict, new: dict) -> str:
    keys = [k for k in ("format", "fingerprint", "sasaki", "generated", "tolerances")
            if old.get(k) != new.get(k)]
    names = {"fingerprint": "a different spec", "sasaki": "another sasaki version",
             "generated": "other generated code", "tolerances": "other tolerances",
             "format": "another store format"}
    return ", ".join(names[k] for k in keys) or "a different manifest"


def load(out: str | Path):
    """The results of the sweep in ``out`` as a pandas DataFrame, one row per finished
    point, sorted by ``point_id``; ``df.attrs["manifest"]`` is the manifest."""
    import pandas as pd
    import pyarrow.parquet as pq

    out = Path(out)
    manifest = _read_manifest(out / MANIFEST)
    if manifest is None:
        raise StoreError(f"{out} has no {MANIFEST}: not a sweep result directory")
    parts = sorted((out / _PARTS).glob("part-*.parquet"))
    if parts:
        import pyarrow as pa

        df = pa.concat_tables([pq.read_table(p) for p in parts]).to_pandas()
        df = df.sort_values("point_id", kind="stable").reset_index(drop=True)
    else:
        df = pd.DataFrame()
    df.attrs["manifest"] = manifest
    return df
