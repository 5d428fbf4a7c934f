"""The return statuses of the generated C kernels, defined once.

The kernels of ``templates/c/kernels/`` return these integers; ``make derive``
renders :class:`Status` into every generated ``c_<name>.c`` as one
``#define STATUS_<NAME> <value>`` per name (``templates/c/status.h.jinja``,
ahead of the kernels), so the C and the Python that reads its results cannot
drift apart (``tests/test_one_home.py`` reads the defines back).

What each status means, by entry point:

``OK`` (0)
    Every entry point: done (the run finished, the Newton or chord iterations
    converged, the level solve passed its verification).
``NOT_CONVERGED`` (1) .. ``STEPS_CAPPED`` (6)
    The shooting kernel (``kernels/shoot.h``: ``shoot_newton``,
    ``shoot_solve``): why its iterations stopped short of convergence.
``BAD_ARGUMENTS`` (-1)
    Every entry point: the arguments were rejected before any work (a negative
    step count, a column index out of range, a malformed shooting problem).
``NO_MEMORY`` (-2)
    The shooting kernel: a scratch allocation failed.
``SWITCHES_FULL`` (-2)
    The switch-located CF4 (``kernels/located.h``): a saturation switch beyond
    the ``max_events`` the caller allowed (the states after it are not
    computed).  The same value as ``NO_MEMORY``, which that kernel never
    returns; an alias of it in the enum.
``LIMIT_SPENT`` (-3)
    The long runs (``cf4_run_cols``, ``rk_run_cols``, ``cf4_located``): the
    :class:`sasaki.bvp.budget.RunLimit` handed to the run is spent
    (``LIMIT_STATUS`` there).

A non-negative return of ``cf4_located`` is the number of switches, not a
status.
"""
from __future__ import annotations

import enum

__all__ = ["Status", "C_PREFIX", "c_defines"]

#: what every status's C name starts with: ``STATUS_<NAME>``
C_PREFIX = "STATUS_"


class Status(enum.IntEnum):
    """A C kernel's return status (module docstring: which entry point returns which)."""

    OK = 0
    #: Newton or chord: ``max_iter`` iterations without convergence (a chord step
    #: that did not halve ``|F|_inf``)
    NOT_CONVERGED = 1
    #: damped Newton: the line search failed (the Python path adds Levenberg-Marquardt)
    LINE_SEARCH_FAILED = 2
    #: a residual or a Newton step is not finite
    NON_FINITE = 3
    #: the Jacobian is singular (its LU factorisation failed)
    SINGULAR = 4
    #: the level solve's integration-error verification did not pass in 6 rounds
    UNVERIFIED = 5
    #: the level solve would need more steps than its states buffer holds
    STEPS_CAPPED = 6
    BAD_ARGUMENTS = -1
    NO_MEMORY = -2
    SWITCHES_FULL = -2
    LIMIT_SPENT = -3


def c_defines() -> list[tuple[str, int]]:
    """``(C name, value)`` of every status, aliases included, in definition order."""
    return [(C_PREFIX + name, int(member)) for name, member in Status.__members__.items()]
