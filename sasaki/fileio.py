"""Atomic file output: every file sasaki (and ``sasaki.derive``) writes goes through here.

A result file is written to a temporary sibling (same directory, so the final
rename never crosses a file system), flushed to disk with ``fsync`` and then
``os.replace``-d onto its name.  A reader therefore sees either the old file or
the complete new one, never a half-written file, and a writer that raises
leaves the old file untouched and no temporary behind.

The temporary is created with mode ``0o666`` filtered by the process umask,
exactly what a plain ``open(path, "w")`` gives, so every result file gets the
same permissions whichever writer made it (``tempfile.mkstemp`` would give
0600).
"""
from __future__ import annotations

import os
import secrets
from collections.abc import Callable
from pathlib import Path

__all__ = ["write_bytes", "write_text", "write_via", "publish"]


def _fresh_sibling(target: Path) -> Path:
    """Create an empty, unused temporary next to ``target`` and return its path.

    The name keeps ``target``'s suffix, so writers that pick a format from the
    extension (``numpy.savez``, ``Figure.savefig``) treat it like the target.
    """
    for _ in range(100):
        tmp = target.with_name(f".{target.stem}.{secrets.token_hex(6)}.tmp{target.suffix}")
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        except FileExistsError:
            continue
        os.close(fd)
        return tmp
    raise FileExistsError(f"no free temporary name next to {target}")  # pragma: no cover


def _fsync_dir(folder: Path) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:  # a platform that cannot open directories: the rename is still atomic
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def publish(tmp: str | os.PathLike, target: str | os.PathLike) -> Path:
    """Move a finished file ``tmp`` onto ``target`` atomically.

    ``tmp`` must be on the same file system as ``target`` (in practice: in the
    same directory).  Its data is flushed to disk first, and the directory
    entry after the rename, so a crash leaves either the old or the new file.

    Returns
    -------
    Path
        ``target``.
    """
    target = Path(target)
    fd = os.open(tmp, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
    os.replace(tmp, target)
    _fsync_dir(target.parent)
    return target


def write_via(path: str | os.PathLike, writer: Callable[[Path], object]) -> Path:
    """Write ``path`` atomically through ``writer(tmp)``, which writes the file at ``tmp``.

    For writers that need a path or open the file themselves (``numpy.savez``,
    ``Figure.savefig``, a compiler).  ``tmp`` is an existing empty file in
    ``path``'s directory, with ``path``'s suffix and the permissions of a plain
    ``open()``.  If ``writer`` raises, ``tmp`` is removed, ``path`` is left as
    it was, and the exception propagates.  Missing parent directories are created.

    Returns
    -------
    Path
        ``path``.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = _fresh_sibling(path)
    try:
        writer(tmp)
        return publish(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (see :func:`write_via`)."""
    return write_via(path, lambda tmp: tmp.write_bytes(data))


def write_text(path: str | os.PathLike, text: str, encoding: str = "utf-8") -> Path:
    """Write ``text`` to ``path`` atomically (see :func:`write_via`)."""
    return write_bytes(path, text.encode(encoding))
