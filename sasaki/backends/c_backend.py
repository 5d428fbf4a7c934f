"""ctypes loader of a generated C system (a plain shared library, no build deps).

:func:`load_c` compiles ``c_<name>.c`` through the build cache
(:mod:`sasaki.backends.build`) and loads it with ctypes.  Before use it
checks that the source's text hashes to the digest it embeds (else it was
edited), that the library's ``<name>_source_sha256()`` returns that digest
(else it is stale), and that the library has every entry point of a system
library.  The build cache only hands out libraries that match their
recorded checksum; one that still fails to load (a foreign or stale library
with a valid record) is rebuilt once, with one warning on the ``sasaki``
logger, and :class:`StaleLibraryError` is raised if the rebuilt one fails too.

All entry points take raw pointers (``argtypes`` are ``c_void_p`` /
``c_long`` / ``c_double``, set once), so a call costs one ctypes dispatch.
"""
from __future__ import annotations

import _ctypes
import ctypes
import logging
from pathlib import Path

from .build import build_shared, embedded_digest, library_checksum, source_digest

__all__ = ["CLibrary", "StaleLibraryError", "load_c", "load_library"]

_P = ctypes.c_void_p
_L = ctypes.c_long
_D = ctypes.c_double

log = logging.getLogger("sasaki")


class StaleLibraryError(RuntimeError):
    """A compiled library does not match its generated source (stale, foreign or
    lacking entry points), or a source does not match its embedded digest."""


def _dlclose(lib: ctypes.CDLL) -> None:
    """Unload a rejected library, so loading its path again maps the file anew
    (``dlopen`` of an already loaded path returns the loaded object)."""
    close = getattr(_ctypes, "dlclose", None)  # POSIX only
    if close is not None:
        close(lib._handle)


class CLibrary:
    """A loaded generated library: raw ctypes functions with argtypes set.

    Attributes ``rhs_p, jac_p, stage_p, stage_jac_p`` (and ``outputs_p`` for
    systems with derived outputs, ``stage_switch_p``, the stage map then
    ``M_raw``, for those with ``M_raw``) take ``(y, P, out)``;
    ``*_batch_p`` take ``(m, y, P, out)``; ``cf4_p`` takes
    ``(y0, t0, h, n_steps, P, states)`` and ``cf4_sens_p`` additionally
    ``(stm, stm_all)``; ``rk8_p`` (RKMK8) as ``cf4_p``; ``cf4_sens_cols_p`` and
    ``rk8_sens_cols_p`` take ``(y0, t0, h, n_steps, P, nc, cols, states, stm)``;
    ``rk8_segments_p`` takes ``(M, y0s, h, steps, P, nc, cols, states, stms, lim)``;
    ``cf4_located_p`` (systems with the output ``M_raw``) ``(y0, h, n_steps, P,
    M_max, states, events, max_events, lim)``; ``lim`` is a run limit
    (:class:`sasaki.bvp.budget.RunLimit`, 0: none).
    Pointers are ints (``ndarray.ctypes.data``).
    """

    def __init__(self, name: str, lib_path: Path, digest: str):
        self.name = name
        self.path = Path(lib_path)
        self.lib = ctypes.CDLL(str(self.path))
        try:
            self._bind(name, digest)
        except BaseException:
            _dlclose(self.lib)
            raise

    def _bind(self, name: str, digest: str) -> None:
        f = self._fn
        sha = f("source_sha256", [], ctypes.c_char_p)
        got = sha().decode()
        if got != digest:
            raise StaleLibraryError(
                f"{self.path}: library was built from source {got[:16]}..., "
                f"but the generated source is {digest[:16]}...; rebuild (delete the cache entry)"
            )
        self.digest = digest
        self.n = f("state_size", [], ctypes.c_int)()
        self.n_triv = f("triv_size", [], ctypes.c_int)()
        self.n_packed = f("packed_size", [], ctypes.c_int)()
        fns = ["rhs", "jac", "stage", "stage_jac"]
        if hasattr(self.lib, f"{name}_outputs_p"):  # tracking systems only
            fns.append("outputs")
        if hasattr(self.lib, f"{name}_stage_switch_p"):  # ... with the output M_raw
            fns.append("stage_switch")
        for fn in fns:
            setattr(self, fn + "_p", f(fn + "_p", [_P, _P, _P], None))
            setattr(self, fn + "_batch_p", f(fn + "_batch_p", [_L, _P, _P, _P], None))
        self.cf4_p = f("cf4_p", [_P, _D, _D, _L, _P, _P], ctypes.c_int)
        self.cf4_sens_p = f("cf4_sens_p", [_P, _D, _D, _L, _P, _P, _P, _P], ctypes.c_int)
        # column-selective tangents and the RKMK8 kernel (libraries generated before
        # these entry points existed lack them: the attributes are then None)
        cols = [_P, _D, _D, _L, _P, ctypes.c_int, _P, _P, _P]
        self.cf4_sens_cols_p = self._opt("cf4_sens_cols_p", cols, ctypes.c_int)
        self.rk8_p = self._opt("rk8_p", [_P, _D, _D, _L, _P, _P], ctypes.c_int)
        self.rk8_sens_cols_p = self._opt("rk8_sens_cols_p", cols, ctypes.c_int)
        self.rk8_segments_p = self._opt(
            "rk8_segments_p", [_L, _P, _P, _P, _P, ctypes.c_int, _P, _P, _P, _P], ctypes.c_int
        )
        # tracking systems: CF4 with the saturation switches located (kernels/located.h)
        self.cf4_located_p = self._opt(
            "cf4_located_p", [_P, _D, _L, _P, _D, _P, _P, ctypes.c_int, _P], ctypes.c_int
        )
        # multiple shooting (single-rotation systems; sasaki.bvp.shooting._CShooter)
        Int = ctypes.c_int
        self.shoot_residual_p = self._opt("shoot_residual_p", [_P, _P, _P, _L, _P, _P, _P, _P], Int)
        self.shoot_newton_p = self._opt(
            "shoot_newton_p",
            [_P, _P, _P, _L, Int, _D, _D, Int, Int, _P, _P, _P, _P, _P, Int, _P, _P, _P],
            Int,
        )
        self.shoot_solve_p = self._opt(
            "shoot_solve_p",
            [_P, _P, _P, _L, _L, _L, Int, _D, _D, _D, _D, Int, _P, _P, _P, _P, Int, _P, _P, _P, _P],
            Int,
        )

    def _opt(self, suffix, argtypes, restype):
        if not hasattr(self.lib, f"{self.name}_{suffix}"):
            return None
        return self._fn(suffix, argtypes, restype)

    def _fn(self, suffix, argtypes, restype):
        try:
            fn = getattr(self.lib, f"{self.name}_{suffix}")
        except AttributeError:
            raise StaleLibraryError(
                f"{self.path}: no entry point {self.name}_{suffix}: "
                f"not a library of system {self.name!r}"
            ) from None
        fn.argtypes = argtypes
        fn.restype = restype
        return fn


def _check_source(text: str, where: str) -> str:
    digest = embedded_digest(text)
    actual = source_digest(text)
    if actual != digest:
        raise StaleLibraryError(
            f"{where}: the source hashes to {actual[:16]}... but embeds {digest[:16]}...: "
            "it was edited by hand; regenerate it with `python -m sasaki.derive`"
        )
    return digest


def load_library(name: str, source_text: str, lib_path: Path, where: str = "<source>") -> CLibrary:
    """Load an existing library ``lib_path`` and verify it against ``source_text``."""
    return CLibrary(name, lib_path, _check_source(source_text, where))


def load_c(name: str, source_path: Path) -> CLibrary:
    """Build (cached) and load ``source_path`` (``c_<name>.c``)."""
    source_path = Path(source_path)
    text = source_path.read_text()
    digest = _check_source(text, str(source_path))
    lib = build_shared(text, f"c_{name}")
    try:
        return CLibrary(name, lib, digest)
    except (OSError, StaleLibraryError) as e:
        log.warning("cached C library %s does not load (%s); rebuilding it", lib, e)
        reject = library_checksum(lib)
    lib = build_shared(text, f"c_{name}", reject=reject)
    try:
        return CLibrary(name, lib, digest)
    except (OSError, StaleLibraryError) as e:
        raise StaleLibraryError(
            f"{lib}: the freshly built library of system {name!r} does not load: {e}"
        ) from e
