"""Exceptions of the sasaki runtime."""
from __future__ import annotations

from collections.abc import Iterable
from typing import Any

__all__ = ["CompilationError", "BVPConvergenceError", "ScenarioError"]


class CompilationError(RuntimeError):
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


class BVPConvergenceError(RuntimeError):
    """A boundary-value solve did not converge.

    Attributes
    ----------
    residual_history : list of float
    best_iterate : object
        The iterate with the smallest residual.
    hint : str
        What to try next.
    """

    def __init__(
        self,
        message: str,
        residual_history: Iterable[float] | None = None,
        best_iterate: Any = None,
        hint: str = "",
    ) -> None:
        self.residual_history = list(residual_history or [])
        self.best_iterate = best_iterate
        self.hint = hint
        super().__init__(message + (f" (hint: {hint})" if hint else ""))


class ScenarioError(ValueError):
    """A scenario (boundary data, parameters, options) is invalid."""
