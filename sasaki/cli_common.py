"""What every ``sasaki`` command shares: the exit-code map, one-line errors, the backend.

The exit codes (:data:`EXIT_CODES`; :func:`exit_code` maps an exception to
one) are those of :mod:`sasaki.cli`'s docstring and ``sasaki --help``.  A
command reports an error as one line on stderr (:func:`_fail`,
:func:`_refuse`), settles its backend before any work (:func:`_backend`) and
is ended by Ctrl-C or SIGTERM through :class:`_Interrupted`.  A deprecated
name it was given (:class:`sasaki.errors.SasakiDeprecationWarning`) is one
line on stderr naming the new one (:func:`_deprecations`), and the command goes on.
"""
from __future__ import annotations

import argparse
import contextlib
import logging
import signal
import sys
import warnings
from collections.abc import Iterator
from typing import Any

from .backends import BACKEND_CHOICES
from .errors import SasakiDeprecationWarning

# Exit codes (the module docstring; exit_code maps an exception to one)
OK = 0
#: the computation ran and failed
FAILED = 1
#: bad usage or input (argparse's code for a usage error)
USAGE_ERROR = 2
#: the shell's code of a process ended by SIGINT (128 + 2)
INTERRUPTED = 130
#: ... by SIGTERM (128 + 15)
TERMINATED = 143


#: the exit codes as ``sasaki --help`` lists them (the module docstring says more)
EXIT_CODES: dict[int, str] = {
    OK: "success",
    FAILED: "the computation ran and failed (no convergence, a time limit spent, an "
            "overflow, a compile error)",
    USAGE_ERROR: "bad usage or input (arguments, a scenario or value, an output location, "
                 "a backend that cannot run, a missing optional dependency)",
    INTERRUPTED: "interrupted (Ctrl-C, SIGINT)",
    TERMINATED: "terminated (SIGTERM)",
}


class _Refused(Exception):
    """A command refused before any work (exit :data:`USAGE_ERROR`); the message says why."""


def exit_code(err: BaseException) -> int:
    """The exit code of a command that raised ``err``.

    :data:`INTERRUPTED` for Ctrl-C; :data:`USAGE_ERROR` for bad usage or input:
    a refusal, a ``ValueError`` (the runtime's input errors subclass it:
    ``ScenarioError``, ``MemoryLimitError``, an unwritable output location),
    an ``ImportError`` (a missing optional dependency); :data:`FAILED` for
    anything else (``BVPConvergenceError``, ``TimeLimitError``,
    ``FloatingPointError``, ``CompilationError``, ``OSError``, ...).
    """
    if isinstance(err, (KeyboardInterrupt, _Interrupted)):
        return INTERRUPTED
    if isinstance(err, (_Refused, ValueError, ImportError)):
        return USAGE_ERROR
    return FAILED


def _fail(command: str, err: Exception) -> int:
    """Print ``err`` as one line (its class and first line) and return its :func:`exit_code`."""
    first = str(err).strip().splitlines()[0] if str(err).strip() else ""
    print(f"sasaki {command}: {type(err).__name__}: {first}", file=sys.stderr)
    return exit_code(err)


def _refuse(command: str, err: Exception) -> int:
    """Print a refusal before any work (its message says why): :data:`USAGE_ERROR`."""
    print(f"sasaki {command}: {err}", file=sys.stderr)
    return USAGE_ERROR


#: what a command may raise and report as one line (anything else is a bug: a traceback)
_REPORTED = (_Refused, ValueError, ImportError, ArithmeticError, RuntimeError, OSError)


def _report(command: str, err: Exception) -> int:
    """:func:`_refuse` for a refusal, else :func:`_fail`."""
    return _refuse(command, err) if isinstance(err, _Refused) else _fail(command, err)


def _backend(args: argparse.Namespace) -> str:
    """``"c"`` or ``"numpy"``: the backend of every step of the command, settled first.

    Raises :class:`_Refused` for a bad ``$SASAKI_BACKEND`` or a C backend
    without a working compiler.
    """
    from .backends import BackendFallbackWarning, build, resolve_backend

    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", BackendFallbackWarning)
            which = resolve_backend(args.backend)
    except ValueError as e:
        raise _Refused(str(e)) from None
    for w in caught:  # the fallback notice, as one line
        print(f"sasaki {args.command}: {w.message}", file=sys.stderr)
    if which == "c" and not build.have_compiler():
        named = "--backend c" if args.backend == "c" else "SASAKI_BACKEND=c"
        raise _Refused(
            f"{named} needs a working C compiler ({' '.join(build.compiler())!r} does not run); "
            "install one, set CC, or use --backend numpy"
        )
    return which


class _Elapsed(logging.Formatter):
    def format(self, record: logging.LogRecord) -> str:
        return f"[{record.relativeCreated / 1000:6.2f} s] {record.getMessage()}"


def _backend_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--backend", choices=BACKEND_CHOICES, default="auto",
                   help="generated code to run (default: C if a compiler works)")


class _Interrupted(BaseException):
    """Ctrl-C or SIGTERM during a command (raised by the handlers of :func:`main`).

    Not a ``KeyboardInterrupt``: when one is raised inside an import (the
    commands import scipy and matplotlib lazily), CPython ends the process by
    SIGINT at exit even though :func:`main` caught it and returned 130.

    Attributes
    ----------
    signum : int
        The signal (``SIGINT`` or ``SIGTERM``).
    """

    def __init__(self, signum: int = signal.SIGINT):
        super().__init__(signum)
        self.signum = signum


@contextlib.contextmanager
def _deprecations(command: str) -> Iterator[None]:
    """Print each :class:`~sasaki.errors.SasakiDeprecationWarning` raised inside as one
    line on stderr (``sasaki <command>: deprecated: ...``), once per message; every
    other warning is shown as before."""
    shown: set[str] = set()
    with warnings.catch_warnings():
        warnings.simplefilter("always", SasakiDeprecationWarning)
        previous = warnings.showwarning

        def show(message: Any, category: type[Warning], *args: Any, **kwargs: Any) -> None:
            if not issubclass(category, SasakiDeprecationWarning):
                previous(message, category, *args, **kwargs)
            elif str(message) not in shown:
                shown.add(str(message))
                print(f"sasaki {command}: deprecated: {message}", file=sys.stderr)

        warnings.showwarning = show
        yield
