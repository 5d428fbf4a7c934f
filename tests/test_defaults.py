"""sasaki.defaults: one documented definition of each default, cited where it is used."""
from __future__ import annotations

import ast
import inspect
from pathlib import Path

import numpy as np
import pytest

from sasaki import defaults, so3
from sasaki.ocp import direct
from sasaki.sweep.spec import loads_spec


def _documented() -> set[str]:
    """The module's constants that have a ``#:`` comment on the line above them."""
    src = Path(defaults.__file__).read_text(encoding="utf-8").splitlines()
    tree = ast.parse("\n".join(src))
    out = set()
    for node in tree.body:
        if isinstance(node, ast.Assign) and isinstance(node.targets[0], ast.Name):
            if src[node.lineno - 2].lstrip().startswith("#:"):
                out.add(node.targets[0].id)
    return out


def test_every_default_is_exported_and_documented():
    names = [n for n in vars(defaults) if n.isupper()]
    assert sorted(names) == sorted(defaults.__all__)
    assert set(names) <= _documented()
    for n in names:
        assert n in defaults.__doc__, f"{n} is not in the module's overview"
        assert isinstance(getattr(defaults, n), float) and getattr(defaults, n) > 0


def test_the_direct_route_cites_its_defaults():
    """``solve_min_command``'s tol is the constant itself, not an equal literal."""
    tol = inspect.signature(direct.solve_min_command).parameters["tol"].default
    assert tol is defaults.OCP_TOL


def test_a_first_guess_is_checked_to_the_guess_rotation_tolerance():
    """A guess whose attitudes are off SO(3) by more than GUESS_ROTATION_TOL is refused, one
    within it accepted."""
    # R (1 + off): ||R^T R - I||_F = 2 sqrt(3) off to first order
    for off, ok in ((0.1 * defaults.GUESS_ROTATION_TOL, True),
                    (defaults.GUESS_ROTATION_TOL, False)):
        check = direct._guess_function(lambda t, off=off: _guess(t, off), 1.0, 1.0)
        if ok:
            check(np.linspace(0.0, 1.0, 3), None)
        else:
            with pytest.raises(ValueError, match="guess R"):
                check(np.linspace(0.0, 1.0, 3), None)


def _guess(t: np.ndarray, off: float) -> tuple[np.ndarray, ...]:
    R = np.repeat(so3.exp([0.1, 0.2, 0.3])[None] * (1.0 + off), len(t), axis=0)
    z = np.zeros((len(t), 3))
    return R, z, z, z


def test_a_sweep_point_gets_the_default_time_limit():
    text = '[sweep]\nbase = "paper"\n[grid]\n"actuator.C" = { values = [0.5, 1.0] }\n'
    spec = loads_spec(text, "s.toml", Path("."))
    assert spec.time_limit == defaults.TIME_LIMIT
