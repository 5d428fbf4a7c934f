"""Build cache for the generated C: compile once per machine, safely.

* Cache directory: ``$SASAKI_CACHE_DIR`` or ``~/.cache/sasaki``.
* Key: sha256 of (source text, flags, compiler command, ``$CC --version``,
  :data:`CACHE_FORMAT`).
  The library is ``<stem>-<key[:20]>.so``.
* Concurrency: an exclusive ``fcntl.flock`` on ``<stem>-<key>.lock``; the
  compiler writes into a scratch directory inside the cache directory, and
  the finished library is moved into place by :func:`sasaki.fileio.publish`
  (fsync + atomic rename), so readers never see a partial file and concurrent
  processes build once.
* Integrity: the sha256 of each published library is recorded beside it in
  ``<library>.sha256`` (written atomically after the library is in place).
  :func:`build_shared` hashes the library against its record before handing
  out its path, so an empty, truncated, overwritten or foreign file is never
  given to ``dlopen`` (where it would fail with an ``OSError`` or crash the
  process); such a library, or one without a record, is rebuilt, with one
  warning on the ``sasaki`` logger.  Hashing a cached library costs well under
  a millisecond.
* Compiler: ``$CC`` (default ``cc``).  Flags: :data:`DEFAULT_CFLAGS`
  (``-O2``, C99, strict IEEE: never ``-ffast-math``; ``-ffp-contract=off`` so
  no FMA contraction changes the rounding), then :func:`isa_flags`: ``-mavx``
  on an x86-64 CPU that has AVX.  A failed compile raises
  :class:`sasaki.errors.CompilationError` with the command and stderr.

Source digests: a generated C file contains the line
``#define SASAKI_SOURCE_SHA256 "<64 hex>"``; the digest is the sha256 of the
file's text with those 64 characters replaced by zeros
(:func:`source_digest`), and the library returns it from
``<name>_source_sha256()``.
"""
from __future__ import annotations

import fcntl
import functools
import hashlib
import logging
import os
import shlex
import shutil
import subprocess
import tempfile
from pathlib import Path

from sasaki.c_source import (
    DEFAULT_CFLAGS,
    HASH_PLACEHOLDER,
    embed_digest,
    embedded_digest,
    source_digest,
)
from sasaki.errors import CompilationError
from sasaki.fileio import publish, write_text

__all__ = [
    "DEFAULT_CFLAGS",
    "HASH_PLACEHOLDER",
    "cache_dir",
    "compiler",
    "compiler_version",
    "have_compiler",
    "build_shared",
    "isa_flags",
    "source_digest",
    "embedded_digest",
    "embed_digest",
    "library_checksum",
]

log = logging.getLogger("sasaki")
#: Part of every cache key: libraries of an older layout of the cache (before
#: checksum records) get other names, so they are never taken for damaged ones.
CACHE_FORMAT = "2: sha256 record beside each library"
#: :func:`_defect` of a library the caller rejected (the caller says why)
_REJECTED = "was rejected by its loader"

def cache_dir() -> Path:
    d = os.environ.get("SASAKI_CACHE_DIR")
    p = Path(d) if d else Path.home() / ".cache" / "sasaki"
    p.mkdir(parents=True, exist_ok=True)
    return p


def compiler() -> list[str]:
    """The compiler command, from ``$CC`` (default ``cc``), split like a shell."""
    return list(_split_cc(os.environ.get("CC", "cc")))


@functools.lru_cache(maxsize=8)
def _split_cc(cc: str) -> tuple[str, ...]:
    # cached: a sweep asks at every point (through resolve_backend and the loader)
    return tuple(shlex.split(cc)) or ("cc",)


@functools.cache
def _version(cmd: tuple[str, ...]) -> str | None:
    exe = shutil.which(cmd[0])
    if exe is None:
        return None
    try:
        r = subprocess.run(
            [*cmd, "--version"], capture_output=True, text=True, timeout=30
        )
    except (OSError, subprocess.SubprocessError):
        return None
    if r.returncode != 0:
        return None
    return exe + "\n" + r.stdout


def compiler_version() -> str | None:
    """``$CC --version`` output (with the resolved path), or None if no compiler."""
    return _version(_split_cc(os.environ.get("CC", "cc")))


def have_compiler() -> bool:
    return compiler_version() is not None


#: what :func:`isa_flags` adds on an x86-64 CPU with AVX
AVX_FLAGS: tuple[str, ...] = ("-mavx",)


def isa_flags() -> tuple[str, ...]:
    """The instruction-set flags every build adds to :data:`DEFAULT_CFLAGS`.

    ``$SASAKI_ISA_FLAGS`` if set (split like a shell; empty: none), else
    :data:`AVX_FLAGS` when ``/proc/cpuinfo`` shows an x86-64 CPU with AVX and
    the compiler accepts them, else none.

    Why: with the VEX (three-operand) encoding of AVX the generated stage maps
    lose the register copies of SSE's two-operand form, 23 % of their
    instructions, and a tracking run costs 0.73-0.81x, an RKMK8 run 0.87-0.91x
    (``benchmarks/bench_isa.py``).  Only the encoding changes: every
    operation is the same IEEE operation (no FMA: ``-ffp-contract=off``; no
    reassociation without ``-ffast-math``), so the results are bit for bit
    those of the baseline build (``tests/test_backends.py``).  The flags are
    part of the cache key, so a machine without AVX never loads such a build
    from a shared cache.
    """
    env = os.environ.get("SASAKI_ISA_FLAGS")
    if env is not None:
        return tuple(shlex.split(env))
    return _detected_isa(_split_cc(os.environ.get("CC", "cc")))


@functools.cache
def _detected_isa(cmd: tuple[str, ...]) -> tuple[str, ...]:
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next((ln for ln in f if ln.startswith("flags")), "")
    except OSError:
        return ()
    flags = cpu.split()
    if "avx" not in flags or "lm" not in flags or not _accepts(cmd, AVX_FLAGS):
        return ()
    return AVX_FLAGS


def _accepts(cmd: tuple[str, ...], flags: tuple[str, ...]) -> bool:
    """Whether the compiler ``cmd`` takes ``flags`` (a syntax-only compile of an empty unit)."""
    if _version(cmd) is None:
        return False
    try:
        r = subprocess.run([*cmd, *flags, "-fsyntax-only", "-x", "c", os.devnull],
                           capture_output=True, timeout=30)
    except (OSError, subprocess.SubprocessError):
        return False
    return r.returncode == 0


def _record(lib: Path) -> Path:
    return lib.with_name(lib.name + ".sha256")


def _file_sha256(path: Path) -> str:
    with open(path, "rb") as f:
        return hashlib.file_digest(f, "sha256").hexdigest()


def library_checksum(lib: str | os.PathLike) -> str | None:
    """The sha256 recorded for the cached library ``lib``, or None if it has none."""
    try:
        return _record(Path(lib)).read_text().strip() or None
    except (OSError, UnicodeDecodeError):
        return None


def _defect(lib: Path, reject: str | None) -> str | None:
    """Why the cached ``lib`` cannot be used (None: it matches its record)."""
    recorded = library_checksum(lib)
    try:
        actual, size = _file_sha256(lib), lib.stat().st_size
    except FileNotFoundError:
        return "is missing"
    except OSError as e:
        return f"cannot be read ({e.strerror})"
    if recorded is None:
        return "has no checksum record"
    if actual != recorded:
        return "is empty" if size == 0 else f"does not match its checksum ({size} bytes)"
    if actual == reject:
        return _REJECTED
    return None


def build_shared(
    source: str,
    stem: str,
    flags: tuple[str, ...] | None = None,
    reject: str | None = None,
) -> Path:
    """Compile ``source`` (C text) to a cached shared library and return its path.

    ``flags`` default to :data:`DEFAULT_CFLAGS` plus :func:`isa_flags`.

    The returned library matches its recorded checksum (see the module
    docstring); a cached one that does not is rebuilt, with one warning.

    Parameters
    ----------
    reject : str, optional
        The checksum of a cached library the caller found unusable (it does
        not load, or lacks symbols): rebuild it, unless another process has
        replaced it since.

    Raises :class:`~sasaki.errors.CompilationError` if there is no compiler or
    the compile fails.
    """
    cmd = compiler()
    version = compiler_version()
    if version is None:
        raise CompilationError(cmd, f"compiler {cmd[0]!r} not found or not runnable")
    if flags is None:
        flags = DEFAULT_CFLAGS + isa_flags()
    h = hashlib.sha256()
    for part in (source, "\0".join(flags), "\0".join(cmd), version, CACHE_FORMAT):
        h.update(part.encode())
        h.update(b"\x00\x01")
    key = h.hexdigest()
    cdir = cache_dir()
    lib = cdir / f"{stem}-{key[:20]}.so"
    if _defect(lib, reject) is None:
        return lib
    lock_path = cdir / f"{stem}-{key[:20]}.lock"
    with open(lock_path, "a+") as lock:
        fcntl.flock(lock.fileno(), fcntl.LOCK_EX)
        try:
            defect = _defect(lib, reject)
            if defect is None:  # another process built or repaired it while we waited
                return lib
            if defect is not _REJECTED and (lib.exists() or _record(lib).exists()):
                log.warning("cached C library %s %s; rebuilding it", lib, defect)
            # a first compile takes seconds to a minute: say what and where, once
            log.info("compiling %s with %s (once; cached as %s)", stem, cmd[0], lib)
            _compile(source, stem, cmd + list(flags), lib)
        finally:
            fcntl.flock(lock.fileno(), fcntl.LOCK_UN)
    return lib


def _compile(source: str, stem: str, cmd: list[str], lib: Path) -> None:
    """Compile ``source`` with ``cmd`` and publish it as ``lib`` with its checksum record.

    The caller holds the lock of ``lib``.  The library is published before its
    record, so a reader that sees the record sees the library it describes.
    """
    # scratch source and output in the cache directory, so the finished
    # library is published by a rename on one file system
    with tempfile.TemporaryDirectory(prefix=f".{stem}-", dir=lib.parent) as scratch:
        src_tmp = Path(scratch) / f"{stem}.c"
        lib_tmp = Path(scratch) / f"{stem}.so"
        src_tmp.write_text(source)
        command = [*cmd, "-o", str(lib_tmp), str(src_tmp), "-lm"]
        try:
            r = subprocess.run(command, capture_output=True, text=True)
            if r.returncode != 0:
                raise CompilationError(command, r.stderr)
            digest = _file_sha256(lib_tmp)
            publish(lib_tmp, lib)
            write_text(_record(lib), digest + "\n")
        except OSError as e:
            raise CompilationError(command, str(e)) from e
