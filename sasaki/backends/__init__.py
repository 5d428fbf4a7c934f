"""Runtime backends of the generated dynamics: numpy modules and C libraries.

* :func:`load_numpy_module` imports ``numpy_<name>.py`` (the package
  ``sasaki.generated`` by default, or any directory).
* :func:`load_c_library` builds ``c_<name>.c`` through the cache of
  :mod:`sasaki.backends.build` and loads it with ctypes
  (:mod:`sasaki.backends.c_backend`); a damaged or foreign cached library is
  detected (before ``dlopen``, by its checksum record) and rebuilt, with one
  warning on the ``sasaki`` logger.  Loaded libraries are kept per process.
* :func:`resolve_backend` implements the choice ``"auto" | "c" | "numpy"``:
  an explicit argument wins; ``"auto"`` reads ``$SASAKI_BACKEND``, and
  otherwise picks C when a compiler runs, else numpy with exactly one
  :class:`BackendFallbackWarning` per process.
"""
from __future__ import annotations

import functools
import hashlib
import importlib
import importlib.util
import os
import sys
import warnings
from pathlib import Path

from .build import have_compiler, isa_flags

__all__ = [
    "BackendFallbackWarning",
    "generated_dir",
    "load_numpy_module",
    "load_c_library",
    "resolve_backend",
]

BACKEND_CHOICES = ("auto", "c", "numpy")


class BackendFallbackWarning(RuntimeWarning):
    """No C compiler: the numpy backend is used instead."""


_warned = False


@functools.lru_cache(maxsize=1)
def generated_dir() -> Path:
    """The directory of the ``sasaki.generated`` package (resolved once: a sweep
    loads its systems at every point)."""
    import sasaki.generated as g

    return Path(g.__file__).resolve().parent


def _is_default(directory) -> bool:
    return directory is None or Path(directory).resolve() == generated_dir()


def load_numpy_module(name: str, directory=None):
    """Import ``numpy_<name>.py`` from ``directory`` (default: sasaki.generated)."""
    if _is_default(directory):
        return importlib.import_module(f"sasaki.generated.numpy_{name}")
    path = Path(directory).resolve() / f"numpy_{name}.py"
    if not path.exists():
        raise FileNotFoundError(path)
    tag = hashlib.sha256(str(path).encode() + path.read_bytes()).hexdigest()[:12]
    modname = f"_sasaki_generated_{tag}_numpy_{name}"
    if modname in sys.modules:
        return sys.modules[modname]
    spec = importlib.util.spec_from_file_location(modname, path)
    assert spec is not None and spec.loader is not None  # a .py file path always has both
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    sys.modules[modname] = mod
    return mod


_clib_cache: dict = {}


def load_c_library(name: str, directory=None):
    """Build (cached on disk) and load ``c_<name>.c`` from ``directory``.

    Raises :class:`sasaki.errors.CompilationError` if it cannot be compiled and
    :class:`~sasaki.backends.c_backend.StaleLibraryError` if even a freshly
    built library does not load.
    """
    from .c_backend import load_c

    d = generated_dir() if directory is None else Path(directory).resolve()
    # os.path and os.stat, not pathlib: a sweep loads its systems at every point
    path = os.path.join(d, f"c_{name}.c")
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise FileNotFoundError(path) from None
    key = (path, st.st_mtime_ns, st.st_size, os.environ.get("CC", "cc"), isa_flags())
    lib = _clib_cache.get(key)
    if lib is None:
        lib = _clib_cache[key] = load_c(name, Path(path))
    return lib


def resolve_backend(backend: str = "auto") -> str:
    """``"c"`` or ``"numpy"`` for the requested ``backend`` (see module doc)."""
    global _warned
    if backend not in BACKEND_CHOICES:
        raise ValueError(f"backend must be one of {BACKEND_CHOICES}, got {backend!r}")
    if backend == "auto":
        raw = os.environ.get("SASAKI_BACKEND", "auto")
        env = raw.strip().lower() or "auto"
        if env not in BACKEND_CHOICES:
            raise ValueError(
                f"environment variable SASAKI_BACKEND={raw!r} is not a backend; "
                f"accepted values: {', '.join(BACKEND_CHOICES)}"
            )
        backend = env
    if backend != "auto":
        return backend
    if have_compiler():
        return "c"
    if not _warned:
        _warned = True
        warnings.warn(
            f"no C compiler ({os.environ.get('CC', 'cc')!r} is not runnable): using the "
            "numpy backend; set CC or install gcc for the fast C backend "
            "and the integrator kernels",
            BackendFallbackWarning,
            stacklevel=3,
        )
    return "numpy"
