"""The knot and end conditions of a spline, as linear maps on the knot jets.

The conditions themselves are derived from the engine's boundary terms and
shipped as ``generated/knot_conditions.json`` (:mod:`sasaki.derive.knots`):
at an interior knot with only the attitude given the jets
``W0 .. W_(2k-3)`` are continuous and the top one ``W_(2k-2)`` jumps; with
the velocity given too, fewer are continuous; at a free end some jets are
fixed linear combinations of lower ones.  This module turns them into the
two linear maps the Newton iteration of :mod:`sasaki.spline.newton` uses,
per knot ``i``:

* the start jets ``s_i = c_i + E_i u_i`` (shape=[d m]) of segment ``i`` from
  its unknowns ``u_i`` (``m = 2k - 1`` jets ``W0 .. W_(2k-2)``, ``d`` components
  each: 3 on SO(3), the twists' 6 on SE(3) and 3 on SE(2));
* the rows at knot ``i + 1``: the mismatch ``log(g_(i+1)^-1 g_end)`` of the group
  element, then ``P_(i+1) w_end - Q_(i+1) s_(i+1) - d_(i+1)`` on the end jets
  ``w_end`` of segment ``i``.

On SE(3) and SE(2) the conditions are read from the groups' own file,
``generated/knot_conditions_groups.json``, derived from the generic engine's
boundary terms on each group (:data:`CONDITION_FILES`); there is no fallback to
SO(3)'s.
"""
from __future__ import annotations

import functools
import json
from dataclasses import dataclass
from importlib import resources

import numpy as np

from sasaki.errors import InputError

__all__ = ["CONDITION_FILES", "SplineProblem", "SPLINE_PROBLEMS", "KnotMaps", "knot_conditions",
           "end_rules"]

#: the generated file of each group's knot conditions (in ``sasaki.generated``): SO(3)'s
#: ``{"functionals": ...}``, the other groups' ``{"groups": {group: ...}}``
CONDITION_FILES = {"SO3": "knot_conditions.json", "SE3": "knot_conditions_groups.json",
                   "SE2": "knot_conditions_groups.json"}


@dataclass(frozen=True)
class SplineProblem:
    """One spline problem: its system, functional and end rule (see :data:`SPLINE_PROBLEMS`)."""

    name: str
    system: str  # the generated system (sasaki.layouts)
    functional: str  # its entry in generated/knot_conditions.json
    scalars: tuple[str, ...]  # tension parameters
    #: jets fixed at an end whose velocity is given, besides W0: "W1" (given,
    #: ``quintic_tension``) or "natural" (the velocity_given natural conditions)
    given_end: str


SPLINE_PROBLEMS = {
    "cubic": SplineProblem("cubic", "cubic", "cubic_tension", (), "natural"),
    "cubic_tension": SplineProblem("cubic_tension", "cubic_tension", "cubic_tension", ("eps",),
                                   "natural"),
    "quintic_tension": SplineProblem("quintic_tension", "quintic_tension", "quintic_tension",
                                     ("eps1", "eps2"), "W1"),
    "natural_quintic_tension": SplineProblem(
        "natural_quintic_tension", "quintic_tension", "quintic_tension", ("eps1", "eps2"),
        "natural"),
}


@functools.cache
def knot_conditions(group: str = "SO3") -> dict:
    """The knot conditions of ``group`` (a key of :data:`CONDITION_FILES`):
    ``{functional: conditions}``.  An :class:`~sasaki.errors.InputError` when the
    group's file has not been generated."""
    source = resources.files("sasaki.generated").joinpath(CONDITION_FILES[group])
    data = json.loads(source.read_text()) if source.is_file() else {}
    found = data.get("functionals") if group == "SO3" else data.get("groups", {}).get(group)
    if found is None:
        raise InputError(f"splines on {group} need its knot conditions in "
                         f"generated/{CONDITION_FILES[group]}, derived from the engine's "
                         f"boundary terms on {group}: run python -m sasaki.derive")
    return found


def _coefficient(expr: str, params: dict) -> float:
    """A scalar coefficient of the JSON (``"eps2**2"``, or ``""`` for none) at ``params``."""
    return float(eval(expr, {"__builtins__": {}}, dict(params)))  # noqa: S307 - generated, tiny


def end_rules(problem: SplineProblem, velocity_given: bool, params: dict,
              group: str = "SO3") -> dict:
    """The jets fixed at an end: ``{jet: (value key or None, {lower jet: coefficient})}``.

    ``value key`` names the datum the jet equals (``"W0"`` the end velocity,
    ``"W1"`` the end acceleration of ``quintic_tension``), ``None`` a natural
    condition ``jet = sum coefficient * lower``.
    """
    cond = knot_conditions(group)[problem.functional]["natural_end"]
    if not velocity_given:
        rules = cond["velocity_free"]
        return {j: (None, {lo: _coefficient(c, params) for lo, c in r.items()})
                for j, r in rules.items()}
    out: dict[str, tuple[str | None, dict[str, float]]] = {"W0": ("W0", {})}
    if problem.given_end == "W1":
        out["W1"] = ("W1", {})
    else:
        out.update({j: (None, {lo: _coefficient(c, params) for lo, c in r.items()})
                    for j, r in cond["velocity_given"].items()})
    return out


@dataclass
class KnotMaps:
    """The linear maps of one knot (module docstring); ``m`` jets of ``d`` components.

    ``E`` (dm, nu) and ``c`` (dm,): start jets of the segment leaving the knot
    (none at the last knot); ``P`` (r, 3m), ``Q`` (r, 3m) and ``d`` (r,): the
    rows after the element's mismatch of the segment arriving at the knot (none
    at the first knot); ``r``, ``dm`` rows and columns.
    """

    E: np.ndarray | None
    c: np.ndarray | None
    P: np.ndarray | None
    Q: np.ndarray | None
    d: np.ndarray | None

    @property
    def nu(self) -> int:
        return 0 if self.E is None else self.E.shape[1]


def _sel(m: int, jets, d: int = 3) -> np.ndarray:
    """Rows selecting ``jets`` (names ``W<k>``) from the stacked jets (dm,)."""
    S = np.zeros((d * len(jets), d * m))
    for r, j in enumerate(jets):
        k = int(j[1:])
        S[d * r:d * r + d, d * k:d * k + d] = np.eye(d)
    return S


def _parametrise(m: int, rules: dict, data: dict, d: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """``(E, c)`` with ``s = c + E u`` meeting ``rules`` (:func:`end_rules`); ``u`` holds
    the free jets in increasing order.  A rule's lower jets are free or fixed earlier."""
    free = [k for k in range(m) if f"W{k}" not in rules]
    E = np.zeros((d * m, d * len(free)))
    c = np.zeros(d * m)
    for col, k in enumerate(free):
        E[d * k:d * k + d, d * col:d * col + d] = np.eye(d)
    for j in sorted(rules, key=lambda n: int(n[1:])):
        k = int(j[1:])
        key, combo = rules[j]
        rows = slice(d * k, d * k + d)
        if key is not None:
            c[rows] = data[key]
        for lo, coef in combo.items():
            lr = slice(d * int(lo[1:]), d * int(lo[1:]) + d)
            E[rows] += coef * E[lr]
            c[rows] += coef * c[lr]
    return E, c


def _end_rows(m: int, rules: dict, data: dict, n: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """``(P, d)``: the end rows ``P w - d = 0`` of ``rules`` on the end jets ``w`` (nm,),
    ``n`` components a jet."""
    P = np.zeros((n * len(rules), n * m))
    d = np.zeros(n * len(rules))
    for r, j in enumerate(sorted(rules, key=lambda n: int(n[1:]))):
        key, combo = rules[j]
        k = int(j[1:])
        P[n * r:n * r + n, n * k:n * k + n] = np.eye(n)
        for lo, coef in combo.items():
            lk = int(lo[1:])
            P[n * r:n * r + n, n * lk:n * lk + n] -= coef * np.eye(n)
        if key is not None:
            d[n * r:n * r + n] = data[key]
    return P, d


def knot_maps(problem: SplineProblem, params: dict, velocities: np.ndarray,
              ends: dict, group: str = "SO3") -> list[KnotMaps]:
    """The maps of every knot ``0 .. N``.

    Parameters
    ----------
    problem : SplineProblem
    params : dict
        The tension scalars (for the natural conditions' coefficients).
    velocities : ndarray, shape=[N + 1, d]
        The given body velocities (twists), NaN rows where a knot's velocity is free.
    ends : dict
        ``{"W1_0": (d,), "W1_T": (d,)}``: the end accelerations of ``quintic_tension``.
    group : {"SO3", "SE3", "SE2"}
        Whose conditions (:func:`knot_conditions`); ``d`` is the width of
        ``velocities``.
    """
    kc = knot_conditions(group)[problem.functional]
    m = len(kc["state_jets"])
    N, dim = velocities.shape[0] - 1, velocities.shape[1]
    out = []
    attitude = None  # the maps of an attitude-only knot: the same at every one (read-only)
    for i in range(N + 1):
        given = bool(np.isfinite(velocities[i]).all())
        if 0 < i < N and not given and attitude is not None:
            out.append(attitude)
            continue
        if i in (0, N):
            rules = end_rules(problem, given, params, group)
            data = {"W0": velocities[i], "W1": ends["W1_0" if i == 0 else "W1_T"]}
            E, c = _parametrise(m, rules, data, dim) if i == 0 else (None, None)
            P, d = _end_rows(m, rules, data, dim) if i == N else (None, None)
            out.append(KnotMaps(E, c, P, None if P is None else np.zeros_like(P), d))
            continue
        knot = kc["velocity_knot" if given else "attitude_knot"]
        rules = {"W0": ("W0", {})} if given else {}
        E, c = _parametrise(m, rules, {"W0": velocities[i]}, dim)
        cont = [j for j in knot["continuous"] if j not in rules]
        S = _sel(m, cont, dim)
        Pg, dg = _end_rows(m, rules, {"W0": velocities[i]}, dim)
        P = np.vstack([Pg, S])
        Q = np.vstack([np.zeros_like(Pg), S])
        d = np.concatenate([dg, np.zeros(S.shape[0])])
        out.append(KnotMaps(E, c, P, Q, d))
        if not given:
            for a in (E, c, P, Q, d):
                a.flags.writeable = False
            attitude = out[-1]
    return out
