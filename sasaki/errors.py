"""Exceptions of the sasaki runtime."""
from __future__ import annotations

from collections.abc import Iterable
from typing import Any

__all__ = ["SasakiError", "InputError", "ConvergenceError", "AccuracyError", "AccuracyWarning",
           "CompilationError", "BVPConvergenceError", "MemoryLimitError", "ScenarioError",
           "TimeLimitError", "SasakiDeprecationWarning"]


class SasakiError(Exception):
    """Base of every error sasaki raises: ``except sasaki.SasakiError`` catches them all.

    Each error also derives from the builtin a caller would catch without
    sasaki in mind: bad input from ``ValueError`` (:class:`InputError`), a
    solve that did not converge from ``RuntimeError``
    (:class:`ConvergenceError`), an integration that missed its accuracy from
    ``FloatingPointError`` (:class:`AccuracyError`).
    """


class InputError(SasakiError, ValueError):
    """An argument, a file or an option is invalid; the message names the value and the fix."""


class ConvergenceError(SasakiError, RuntimeError):
    """An iterative solve (Newton, the rescue ladder, IPOPT) did not converge."""


class AccuracyError(SasakiError, FloatingPointError):
    """An integration's estimated error is above what a result may carry."""


class CompilationError(SasakiError, RuntimeError):
    """A C compile failed (or no compiler could be run).

    Attributes
    ----------
    command : list of str
        The command that was run.
    stderr : str
        The compiler's standard error.
    """

    def __init__(self, command: Iterable[Any], stderr: str) -> None:
        self.command = list(command)
        self.stderr = stderr
        super().__init__(
            "compilation failed: " + " ".join(map(str, self.command)) + "\n" + (stderr or "")
        )


class BVPConvergenceError(ConvergenceError):
    """A boundary-value solve did not converge (or its time budget was spent).

    ``str()`` is one summary line (what failed, the best residual, the stage
    reached, a hint); the details are attributes.

    Attributes
    ----------
    residual_history : list of float
        ``|F|_inf`` of every residual evaluated.
    best_iterate : object
        The iterate with the smallest residual (for ``solve_bvp``: the initial
        state ``(n,)`` it starts from; ``None`` if no residual was finite).
    hint : str
        What to try next.
    stages : tuple
        The records of the rescue-ladder steps that ran
        (:class:`sasaki.bvp.StageRecord`), in order.
    best_residual : float
        ``|F|_inf`` of ``best_iterate`` (``inf``: none).
    reason : str
        Why the solve stopped when it was not the end of the ladder (the time
        budget, a step refused for its memory); ``""`` otherwise.
    """

    def __init__(
        self,
        message: str,
        residual_history: Iterable[float] | None = None,
        best_iterate: Any = None,
        hint: str = "",
        stages: Iterable[Any] = (),
        best_residual: float = float("inf"),
        reason: str = "",
    ) -> None:
        self.residual_history = list(residual_history or [])
        self.best_iterate = best_iterate
        self.hint = hint
        self.stages = tuple(stages)
        self.best_residual = best_residual
        self.reason = reason
        super().__init__(" ".join((message + (f" (hint: {hint})" if hint else "")).split()))


class ScenarioError(InputError):
    """A scenario (boundary data, parameters, options) is invalid."""


class MemoryLimitError(InputError):
    """An input would make a computation allocate more than the memory limit
    (:func:`sasaki.bvp.budget.check_memory`); refused before the allocation.

    Attributes
    ----------
    what : str
        The quantity that would be allocated.
    need, limit : float
        Its estimated bytes and the limit in bytes.
    """

    def __init__(self, message: str, what: str = "", need: float = 0.0, limit: float = 0.0) -> None:
        self.what, self.need, self.limit = what, need, limit
        super().__init__(message)


class TimeLimitError(SasakiError, RuntimeError):
    """A computation's time limit (or its budget of integrator steps) was spent
    before it ended (:class:`sasaki.bvp.budget.RunLimit`)."""


class AccuracyWarning(RuntimeWarning):
    """A tracking run's estimated integration error is above
    :data:`sasaki.tracking.ACCURACY_WARN`."""


class SasakiDeprecationWarning(DeprecationWarning):
    """A name sasaki still accepts for one release was used; the message names
    the new one (the CLI prints it as one line on stderr)."""
