"""Helpers of the sweep store's tests (``test_sweep_store.py``, ``test_faults_store.py``)."""
from __future__ import annotations

import shutil
import sys
from pathlib import Path

from test_sweep import SMALL, TIMING, _results

#: a sweep of 3 x ``count`` points, ``batch`` points a part (test_sweep's)
SPEC = SMALL
__all__ = ["SPEC", "TIMING", "results", "sweep_cmd", "part_files", "copy_store", "truncate",
           "garbage", "flip_data_byte"]
#: ``df`` without the timing columns
results = _results


def sweep_cmd(*args: str) -> list[str]:
    """The real command line of ``sasaki sweep ARGS``."""
    return [sys.executable, "-m", "sasaki.cli", "sweep", *map(str, args)]


def part_files(out: Path) -> list[Path]:
    """The store's part files, by name."""
    return sorted((Path(out) / "parts").glob("part-*.parquet"))


def copy_store(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    return dst


def truncate(path: Path) -> None:
    """Cut the file in half (a writer that lost the end, outside the store's atomic write)."""
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


def garbage(path: Path) -> None:
    """Replace the file by bytes that are not Parquet, of the same size."""
    path.write_bytes(b"\x5a" * path.stat().st_size)


def flip_data_byte(path: Path, column: str = "cubic.u_L2_J") -> int:
    """Flip one byte inside ``column``'s data (the Parquet footer intact); its offset."""
    import pyarrow.parquet as pq

    meta = pq.ParquetFile(path).metadata.row_group(0)
    names = [meta.column(k).path_in_schema for k in range(meta.num_columns)]
    chunk = meta.column(names.index(column))
    offset = chunk.data_page_offset + chunk.total_compressed_size - 3
    data = bytearray(path.read_bytes())
    data[offset] ^= 0x10
    path.write_bytes(bytes(data))
    return offset

