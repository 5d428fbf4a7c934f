"""``load_system``: the stable import of the generated dynamics.

>>> import numpy as np, sasaki
>>> s = sasaki.load_system("cubic_tension")            # doctest: +SKIP
>>> s.layout, s.params                                 # doctest: +SKIP
>>> f = s.rhs(y, J=J, eps=0.1)                          # doctest: +SKIP
>>> fast = s.bind(J=J, eps=0.1); fast.rhs_into(y, out)  # no checks  # doctest: +SKIP

See :mod:`sasaki.backends.system` for the object's methods and shapes.
"""
from __future__ import annotations

from sasaki.layouts import SYSTEM_NAMES

from .backends import load_c_library, load_numpy_module, resolve_backend
from .backends.system import BoundSystem, System

__all__ = ["load_system", "System", "BoundSystem"]


def load_system(name: str, backend: str = "auto", directory=None) -> System:
    """Load the generated system ``name`` (one of ``sasaki.layouts.SYSTEM_NAMES``).

    ``backend``: ``"auto"`` (``$SASAKI_BACKEND``, else C if a compiler runs,
    else numpy with one warning), ``"c"`` (raises
    :class:`sasaki.errors.CompilationError` if it cannot build) or
    ``"numpy"``.  ``directory``: where the generated files are (default: the
    ``sasaki.generated`` package); used by the tests to load code rendered
    into a temporary folder.  Only the numpy backend lacks nothing but speed:
    its ``integrate_fixed`` runs the reference CF4 of
    :mod:`sasaki.backends.cf4` in Python.
    """
    if name not in SYSTEM_NAMES:
        raise ValueError(f"unknown system {name!r}; expected one of {', '.join(SYSTEM_NAMES)}")
    which = resolve_backend(backend)
    module = load_numpy_module(name, directory)
    clib = load_c_library(name, directory) if which == "c" else None
    return System(name, which, module, clib)
