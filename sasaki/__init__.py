"""sasaki: derive, check and run the dynamics of the generalized Sasaki metric on SO(3).

The public names (:data:`__all__`) are imported on first use (PEP 562), so
``import sasaki`` imports neither numpy's dependants (scipy, matplotlib) nor
the generated code: ``sasaki.solve_bvp`` imports the boundary-value solver
the first time it is read.

Solvers and simulation: :func:`load_system`, :func:`integrate`,
:func:`solve_bvp`, :func:`solve_spline`, :func:`solve_min_command` (the
direct route, CasADi + IPOPT), :func:`simulate`
(the closed loop).  Data: :class:`Scenario`, :func:`load_scenario` (a TOML
file or a built-in name), :class:`BVPSolution`, :class:`SplineSolution`,
:class:`Quaternion`.  Errors: every class of :mod:`sasaki.errors` and the
errors other modules raise to a caller; ``__version__`` is the installed
distribution's version.
"""
from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the names for type checkers (re-exports), and for the derive cache's
    # import closure (derive/cache.py follows import statements, not import_module)
    from .backends import BackendFallbackWarning as BackendFallbackWarning
    from .backends.c_backend import StaleLibraryError as StaleLibraryError
    from .bvp import solve_bvp as solve_bvp
    from .bvp.solution import BVPSolution as BVPSolution
    from .dynamics import load_system as load_system
    from .errors import AccuracyError as AccuracyError
    from .errors import AccuracyWarning as AccuracyWarning
    from .errors import BVPConvergenceError as BVPConvergenceError
    from .errors import CompilationError as CompilationError
    from .errors import ConvergenceError as ConvergenceError
    from .errors import InputError as InputError
    from .errors import MemoryLimitError as MemoryLimitError
    from .errors import SasakiDeprecationWarning as SasakiDeprecationWarning
    from .errors import SasakiError as SasakiError
    from .errors import ScenarioError as ScenarioError
    from .errors import TimeLimitError as TimeLimitError
    from .experiment import OutputPathError as OutputPathError
    from .integration import integrate as integrate
    from .ocp.direct import OCPConvergenceError as OCPConvergenceError
    from .ocp.direct import solve_min_command as solve_min_command
    from .scenario import Scenario as Scenario
    from .scenario import load as load_scenario  # noqa: F401 (a re-export)
    from .so3 import Quaternion as Quaternion
    from .spline import solve_spline as solve_spline
    from .spline.solution import SplineSolution as SplineSolution
    from .spline.solve import SplineWarning as SplineWarning
    from .sweep.run import ClusterError as ClusterError
    from .sweep.spec import SpecError as SpecError
    from .sweep.store import StoreError as StoreError
    from .tracking import simulate as simulate

#: public name -> (module, attribute) it is read from on first use
_EXPORTS: dict[str, tuple[str, str]] = {
    "load_system": ("sasaki.dynamics", "load_system"),
    "integrate": ("sasaki.integration", "integrate"),
    "solve_bvp": ("sasaki.bvp", "solve_bvp"),
    "solve_spline": ("sasaki.spline", "solve_spline"),
    "solve_min_command": ("sasaki.ocp.direct", "solve_min_command"),
    "simulate": ("sasaki.tracking", "simulate"),
    "Scenario": ("sasaki.scenario", "Scenario"),
    "load_scenario": ("sasaki.scenario", "load"),
    "BVPSolution": ("sasaki.bvp.solution", "BVPSolution"),
    "SplineSolution": ("sasaki.spline.solution", "SplineSolution"),
    "Quaternion": ("sasaki.so3", "Quaternion"),
    # sasaki.errors
    "SasakiError": ("sasaki.errors", "SasakiError"),
    "InputError": ("sasaki.errors", "InputError"),
    "ConvergenceError": ("sasaki.errors", "ConvergenceError"),
    "AccuracyError": ("sasaki.errors", "AccuracyError"),
    "AccuracyWarning": ("sasaki.errors", "AccuracyWarning"),
    "BVPConvergenceError": ("sasaki.errors", "BVPConvergenceError"),
    "CompilationError": ("sasaki.errors", "CompilationError"),
    "ScenarioError": ("sasaki.errors", "ScenarioError"),
    "MemoryLimitError": ("sasaki.errors", "MemoryLimitError"),
    "TimeLimitError": ("sasaki.errors", "TimeLimitError"),
    "SasakiDeprecationWarning": ("sasaki.errors", "SasakiDeprecationWarning"),
    "ClusterError": ("sasaki.sweep.run", "ClusterError"),
    # raised to a caller by other modules
    "OCPConvergenceError": ("sasaki.ocp.direct", "OCPConvergenceError"),
    "OutputPathError": ("sasaki.experiment", "OutputPathError"),
    "SpecError": ("sasaki.sweep.spec", "SpecError"),
    "StoreError": ("sasaki.sweep.store", "StoreError"),
    "StaleLibraryError": ("sasaki.backends.c_backend", "StaleLibraryError"),
    "BackendFallbackWarning": ("sasaki.backends", "BackendFallbackWarning"),
    "SplineWarning": ("sasaki.spline.solve", "SplineWarning"),
}

__all__ = ["__version__", *_EXPORTS]


def _version() -> str:
    """The installed distribution's version; from ``pyproject.toml`` when not installed."""
    from importlib import metadata

    try:
        return metadata.version("sasaki")
    except metadata.PackageNotFoundError:  # a source tree on sys.path, not installed
        import tomllib
        from pathlib import Path

        pyproject = Path(__file__).resolve().parents[1] / "pyproject.toml"
        return tomllib.loads(pyproject.read_text(encoding="utf-8"))["project"]["version"]


def __getattr__(name: str):
    if name == "__version__":
        value = _version()
    elif name in _EXPORTS:
        module, attr = _EXPORTS[name]
        value = getattr(import_module(module), attr)
    else:
        raise AttributeError(f"module 'sasaki' has no attribute {name!r}")
    globals()[name] = value  # read once: later reads are plain attribute lookups
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
