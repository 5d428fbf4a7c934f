"""A matrix Lie group a user describes by a basis: its systems derived, checked and emitted.

``derive_user_group(basis, name, out_dir)`` (or ``python -m sasaki.derive.lie.user
--basis basis.npy --name heis3 --out DIR``) takes a basis ``E_0 .. E_{d-1}`` of
``n x n`` matrices and

* computes the structure constants from it, exactly
  (:func:`~sasaki.derive.lie.algebra.from_matrices`: rational entries stay
  rational, a float is the rational of its shortest decimal ``repr``); a
  basis whose span is not closed under the commutator is refused, the error
  naming the commutator that leaves it;
* for each family (:data:`sasaki.layouts.GROUP_FAMILIES`) verifies, exactly at
  rational points, that the SO(3) normal form of its top jet is the jet
  engine's derivation on this algebra for two rational metrics
  (:func:`~sasaki.derive.lie.systems.verify`), builds the first-order system
  with symbolic ``I``, ``Iinv`` by the same
  :func:`~sasaki.derive.lie.systems.algebra_system` as SE(3) and SE(2), and
  checks it against the engine (:func:`~sasaki.derive.lie.systems.check_built`);
* renders it with the numpy templates (``templates/numpy/user_system.py.jinja``:
  the system's module, then its ``FAMILY``, ``GROUP``, ``BASIS`` and
  ``BASIS_EXACT``) into ``out_dir/numpy_<name>_<family>.py``, never into
  ``generated/``.

The runtime loads such a file with ``sasaki.load_system(path)`` (numpy backend,
the group :class:`sasaki.group.MatrixGroup` of ``BASIS``: ``expm``, ``logm``,
Jacobians summed by ``expm``) and solves its boundary problems with
``sasaki.solve_bvp(..., system=that_system, metric=I)``.  There is no C for a
user's group (its kernels need a group header).
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import sympy as sp

from sasaki.errors import InputError
from sasaki.layouts import GROUP_FAMILIES, GROUP_OF

from ..codegen import environment, prepare
from ..codegen.targets import NumpyTarget
from ..first_order import FirstOrderSystem
from .algebra import LieAlgebra, from_matrices
from .systems import algebra_system, check_built, family_normal_form, rational_metric, verify

__all__ = ["FAMILIES", "TEMPLATE", "exact_basis", "user_algebra", "user_system",
           "render_user", "derive_user_group", "main"]

#: every family, in the order they are derived by default
FAMILIES: tuple[str, ...] = tuple(GROUP_FAMILIES)
#: the template of a user's system module
TEMPLATE = "numpy/user_system.py.jinja"
#: the rational metrics the normal form is verified on (:func:`rational_metric`)
VERIFY_ON = ("spd", "spd2")
_NAME = re.compile(r"[a-z][a-z0-9]*\Z")


def _exact(x: object, where: str) -> sp.Rational:
    """One basis entry as an exact rational (a float: the rational of its ``repr``)."""
    if isinstance(x, (float, np.floating)):
        if not np.isfinite(x):
            raise InputError(f"basis entry {where} is {x!r}; give finite numbers")
        x = repr(float(x))
    try:
        r = sp.Rational(x)
    except (TypeError, ValueError):
        raise InputError(f"basis entry {where} is {x!r}, not a rational number; give "
                         "integers, fractions ('1/2') or floats") from None
    return r


def exact_basis(basis: object) -> list[sp.Matrix]:
    """The basis as exact square sympy matrices.

    Parameters
    ----------
    basis : array_like, shape=[d, n, n]
        Numbers, ``fractions.Fraction``, strings such as ``"1/2"`` or sympy
        rationals.

    Raises
    ------
    InputError
        Not ``d >= 1`` square matrices of one size, or an entry that is not a
        finite rational.
    """
    try:
        mats = [list(map(list, E)) for E in basis]  # type: ignore[union-attr]
    except TypeError:
        raise InputError(f"basis must be a sequence of square matrices, got {basis!r}") from None
    n = len(mats[0]) if mats else 0
    if not mats or n == 0 or any(len(E) != n or any(len(r) != n for r in E) for E in mats):
        raise InputError("basis must be d >= 1 square matrices of one size n x n (an array of "
                         f"shape (d, n, n)); got {len(mats)} matrices of rows "
                         f"{[[len(r) for r in E] for E in mats]}")
    return [sp.Matrix(n, n, lambda i, j, E=E, c=c: _exact(E[i][j], f"E_{c}[{i}, {j}]"))
            for c, E in enumerate(mats)]


def _check_name(name: str) -> str:
    if not isinstance(name, str) or not _NAME.match(name):
        raise InputError(f"name {name!r} must be lowercase letters and digits, starting with "
                         "a letter (it names the files and systems: heis3)")
    taken = {s.split("_", 1)[0] for s in GROUP_OF if "_" in s} | set(GROUP_OF)
    if name in taken:
        raise InputError(f"name {name!r} is taken by a built-in system; choose another")
    return name


def user_algebra(basis: object, name: str) -> LieAlgebra:
    """The algebra of ``basis`` (:func:`exact_basis`), named ``name``; labels ``e_0 ..``.

    Raises
    ------
    InputError
        A bad name or basis; a dependent basis; a commutator outside the span
        (the message names it).
    """
    return from_matrices(exact_basis(basis), name=_check_name(name))


def user_system(algebra: LieAlgebra, family: str, *, points: int = 2) -> FirstOrderSystem:
    """The verified first-order system ``<algebra.name>_<family>`` (module docstring).

    ``points`` rational points per metric of :data:`VERIFY_ON` for the normal form,
    one for the built system.  A mismatch raises ``ValueError``.
    """
    if family not in GROUP_FAMILIES:
        raise InputError(f"unknown family {family!r}; expected one of {', '.join(FAMILIES)}")
    terms = family_normal_form(family)
    verify(algebra, family, terms, metrics=VERIFY_ON, points=points)
    built = algebra_system(f"{algebra.name}_{family}", algebra, family, terms,
                           source="sasaki.derive.lie.user")
    check_built(built, algebra, family, rational_metric(algebra, VERIFY_ON[0]), points=1)
    return built


def render_user(system: FirstOrderSystem) -> str:
    """The numpy module of a user's system (:data:`TEMPLATE`), with its basis."""
    target = NumpyTarget()
    ctx = target.context(prepare(system))
    basis = system.extra["algebra"].basis
    return environment().get_template(TEMPLATE).render(
        header=f"generated by sasaki.derive from sasaki.derive.lie.user via templates/"
               f"{TEMPLATE}, DO NOT EDIT",
        family=system.name[len(system.group) + 1:],
        basis=[[[repr(float(x)) for x in E.row(i)] for i in range(E.rows)] for E in basis],
        basis_exact=[[[str(x) for x in E.row(i)] for i in range(E.rows)] for E in basis],
        **ctx,
    )


def derive_user_group(basis: object, name: str, out_dir: str | Path,
                      families: Sequence[str] = FAMILIES) -> dict[str, Path]:
    """Derive, check and write the systems of ``families`` on the group of ``basis``.

    Parameters
    ----------
    basis : array_like, shape=[d, n, n]
        A basis of the Lie algebra (:func:`exact_basis`).
    name : str
        The group's name, lowercase letters and digits (``"heis3"``): the systems
        are ``<name>_<family>``.
    out_dir : str or pathlib.Path
        Created if missing; each system is written (atomically) to
        ``numpy_<name>_<family>.py``.
    families : sequence of str, optional
        Keys of :data:`sasaki.layouts.GROUP_FAMILIES` (default all; each costs
        seconds, the quintics most).

    Returns
    -------
    dict
        family -> the path written.

    Examples
    --------
    >>> import tempfile
    >>> E = [[[0, 1, 0], [0, 0, 0], [0, 0, 0]], [[0, 0, 0], [0, 0, 1], [0, 0, 0]],
    ...      [[0, 0, 1], [0, 0, 0], [0, 0, 0]]]
    >>> paths = derive_user_group(E, "heis3", tempfile.mkdtemp(), families=["geodesic"])
    >>> paths["geodesic"].name
    'numpy_heis3_geodesic.py'
    """
    from sasaki.fileio import write_text

    algebra = user_algebra(basis, name)
    families = list(families)
    for f in families:
        if f not in GROUP_FAMILIES:
            raise InputError(f"unknown family {f!r}; expected one of {', '.join(FAMILIES)}")
    texts = {f: render_user(user_system(algebra, f)) for f in families}
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return {f: write_text(out / f"numpy_{name}_{f}.py", t) for f, t in texts.items()}


def _read_basis(path: str) -> object:
    """A basis from ``.npy`` (numbers) or ``.json`` (nested lists; strings ``"1/2"``)."""
    p = Path(path)
    try:
        if p.suffix == ".json":
            return json.loads(p.read_text())
        return np.load(p, allow_pickle=False)
    except (OSError, ValueError) as exc:
        raise InputError(f"cannot read the basis {path!r} ({exc}); give a .npy array of shape "
                         "(d, n, n) or a .json list of matrices") from None


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m sasaki.derive.lie.user``: 0 written, 2 bad input (one line on stderr)."""
    ap = argparse.ArgumentParser(prog="python -m sasaki.derive.lie.user",
                                 description="Derive the systems of a matrix Lie group "
                                             "given by a basis of its algebra.")
    ap.add_argument("--basis", required=True, help=".npy (d, n, n) or .json list of matrices")
    ap.add_argument("--name", required=True, help="the group's name, e.g. heis3")
    ap.add_argument("--out", required=True, help="the folder to write numpy_<name>_*.py to")
    ap.add_argument("--families", default=",".join(FAMILIES),
                    help=f"comma-separated, default all: {','.join(FAMILIES)}")
    args = ap.parse_args(argv)
    try:
        paths = derive_user_group(_read_basis(args.basis), args.name, args.out,
                                  [f for f in args.families.split(",") if f])
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    for p in paths.values():
        print(p)
    return 0


if __name__ == "__main__":  # pragma: no cover - the command line
    sys.exit(main())
