"""Figures of a sweep (``sasaki sweep plot DIR``), PNG and PDF like the paper's.

* two grid axes: a heat map of the relative difference of one metric
  between two nominals, ``(a - b) / b``, with its zero contour (where the
  winner changes);
* one grid axis: the metric of every nominal against it;
* random samples: a scatter over two axes, coloured by the nominal with the
  smaller metric.

The default axes are the spec's first two, in the spec's order (the
manifest's ``spec["axes"]``).  No point is dropped: ``where`` keeps the
points with the given values of some axes, and where the axes not drawn
(nor fixed by ``where``) still vary, a cell or a curve's point is the
**median** over its points, and the figure says so with the number of points
(in the colour bar's label or the legend; a heat map's cell also shows its
count when the counts differ).  A scatter draws every point.  Failed points
are left out and counted (a blank cell, a gap in a curve, no dot).  Each axis
is labelled with its unit (:func:`sasaki.sweep.spec.axis_unit`), and a curve's
metric with the unit of its J-norm (:func:`sasaki.plot.metric_label`).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..plot import LABELS, _save, metric_label
from ..scenario_schema import nominal_name
from .spec import axis_unit
from .store import load

__all__ = ["plot", "figure", "parse_where"]


def parse_where(items: list[str] | None) -> dict[str, float]:
    """``["maneuver.T=2", ...]`` -> ``{"maneuver.T": 2.0, ...}``; a ``ValueError``
    names an item that is not ``AXIS=NUMBER``."""
    out: dict[str, float] = {}
    for item in items or ():
        name, eq, value = item.partition("=")
        try:
            if not (eq and name.strip()):
                raise ValueError
            out[name.strip()] = float(value)
        except ValueError:
            raise ValueError(f"--where {item!r}: expected AXIS=NUMBER, e.g. maneuver.T=2") \
                from None
    return out


def default_metric(doc: dict) -> str:
    """The metric drawn when none is given: ``u_L2_J``, on an SE(3) base ``u_L2_I``
    (``doc`` a store manifest's spec)."""
    return "u_L2_I" if doc["base"].get("vehicle", {}).get("group") == "SE3" else "u_L2_J"


def plot(out: str | Path, metric: str | None = None, nominals: tuple[str, str] | None = None,
         axes: tuple[str, ...] | None = None, stem: str | Path | None = None,
         where: dict[str, float] | None = None) -> list[Path]:
    """Draw the sweep in ``out`` (:func:`figure`) and return the files written
    (``<stem>.{png,pdf}``; ``stem`` default ``DIR/sweep_<metric>``)."""
    import matplotlib.pyplot as plt

    if metric is None:
        metric = default_metric(load(out).attrs["manifest"]["spec"])
    fig = figure(out, metric, nominals, axes, where)
    try:
        return _save(fig, Path(stem) if stem else Path(out) / f"sweep_{metric}")
    finally:
        plt.close(fig)


def figure(out: str | Path, metric: str | None = None, nominals: tuple[str, str] | None = None,
           axes: tuple[str, ...] | None = None, where: dict[str, float] | None = None):
    """The figure of the sweep in ``out`` (a matplotlib ``Figure``; see the module doc).

    Parameters
    ----------
    metric : str, optional
        A per-nominal column (e.g. ``"u_L2_J"``, ``"M_L2_J"``, ``"max_etau_J"``; on an
        SE(3) base ``"u_L2_I"``, ...; with the bound ``"ff_cost"``); default
        :func:`default_metric`.
    nominals : (a, b), optional
        The two compared (default: the spec's first two); the old name
        ``quintic_tension`` is read as ``natural_quintic_tension`` with a
        :class:`sasaki.errors.SasakiDeprecationWarning`.
    axes : tuple of str, optional
        The axes drawn (default: the spec's first two, or its one).
    where : dict, optional
        ``{axis: value}``: draw only the points with these values.

    Raises
    ------
    ValueError
        An unknown axis, metric or nominal, or a ``where`` that no point meets.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    df = load(out)
    doc = df.attrs["manifest"]["spec"]
    metric = metric or default_metric(doc)
    noms = tuple(nominal_name(n, "nominals") for n in nominals or doc["nominals"][:2])
    spec_axes = list(doc.get("axes") or (doc["grid"] if "grid" in doc else doc["random"]["axes"]))
    axes = tuple(axes or spec_axes[:2])
    if not 1 <= len(set(axes)) == len(axes) <= 2:
        raise ValueError(f"--axes {' '.join(axes)}: give one or two distinct axes of "
                         f"{spec_axes}, and --where for the others")
    where = where or {}
    for a in (*axes, *where, *(f"{n}.{metric}" for n in noms)):
        if a not in df.columns:
            raise ValueError(f"no column {a!r} in {out}; columns: {list(df.columns)}")
    if len(axes) == 2 and "grid" in doc and len(noms) != 2:
        raise ValueError(f"a heat map compares two nominals, got {list(noms)}")
    df = _where(df, where, axes)
    rest = [a for a in spec_axes if a not in axes and a not in where and df[a].nunique() > 1]
    fig, ax = plt.subplots(figsize=(6.4, 4.8), constrained_layout=True)
    if len(axes) == 1:
        _curves(ax, df, axes[0], metric, doc["nominals"], rest)
    elif "grid" in doc:
        _heat_map(fig, ax, df, axes, metric, noms, rest)
    else:
        _scatter(ax, df, axes, metric, doc["nominals"], rest)
    if where:
        fixed = ", ".join(f"{a} = {v:g}" for a, v in where.items())
        ax.set_title(f"{ax.get_title()}; {fixed}" if ax.get_title() else fixed, fontsize=9)
    return fig


def _where(df, where: dict[str, float], axes: tuple[str, ...]):
    """The rows of ``df`` with ``where``'s values (to 1e-9 relative)."""
    keep = np.ones(len(df), dtype=bool)
    for a, v in where.items():
        if a in axes:
            raise ValueError(f"--where {a}={v:g}: {a} is drawn; fix only axes not drawn")
        col = df[a].to_numpy(dtype=float)
        hit = np.isclose(col, v, rtol=1e-9, atol=0.0)
        if not hit.any():
            have = ", ".join(f"{x:g}" for x in np.unique(col)[:12])
            raise ValueError(f"--where {a}={v:g}: no point has that value; {a} takes {have}")
        keep &= hit
    return df[keep]


def _label(axis: str) -> str:
    unit = axis_unit(axis)
    return f"{axis} ({unit})" if unit else axis


def _over(rest: list[str], n: int) -> str:
    """How many points a value summarises, and over which axes ("" for one point)."""
    if n <= 1:
        return ""
    return f"median over {n} points ({', '.join(rest) or 'repeated values'})"


def _median(v: np.ndarray, group: np.ndarray, size: int) -> tuple[np.ndarray, np.ndarray]:
    """Per group ``0..size-1`` the median of the finite ``v`` and how many there are."""
    med, count = np.full(size, np.nan), np.zeros(size, dtype=int)
    for k in np.unique(group):
        x = v[group == k]
        x = x[np.isfinite(x)]
        count[k] = len(x)
        if len(x):
            med[k] = np.median(x)
    return med, count


def _curves(ax, df, x: str, metric: str, noms, rest: list[str]) -> None:
    xs = np.unique(df[x].to_numpy(dtype=float))
    ix = np.searchsorted(xs, df[x].to_numpy(dtype=float))
    per = int(np.bincount(ix, minlength=len(xs)).max())
    for n in noms:
        y, _ = _median(df[f"{n}.{metric}"].to_numpy(dtype=float), ix, len(xs))
        ax.plot(xs, y, marker="o", ms=3, label=LABELS.get(n, n))
    ax.set_xlabel(_label(x))
    ax.set_ylabel(metric_label(metric))
    if per > 1:
        ax.set_title(_over(rest, per), fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend()


def _cells(df, axes) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The grid's distinct values on each drawn axis and each row's cell index."""
    xs, ys = (np.unique(df[c].to_numpy(dtype=float)) for c in axes)
    ix = np.searchsorted(xs, df[axes[0]].to_numpy(dtype=float))
    iy = np.searchsorted(ys, df[axes[1]].to_numpy(dtype=float))
    return xs, ys, ix, iy


def _heat_map(fig, ax, df, axes, metric: str, noms, rest: list[str]) -> None:
    a, b = (df[f"{n}.{metric}"].to_numpy(dtype=float) for n in noms)
    rel = (a - b) / b
    xs, ys, ix, iy = _cells(df, axes)
    cell = iy * len(xs) + ix
    med, count = _median(rel, cell, len(xs) * len(ys))
    Z, count = med.reshape(len(ys), len(xs)), count.reshape(len(ys), len(xs))
    per = np.bincount(cell, minlength=Z.size).reshape(Z.shape)
    lim = np.nanmax(np.abs(Z)) if np.isfinite(Z).any() else 1.0
    mesh = ax.pcolormesh(xs, ys, Z, shading="nearest", cmap="RdBu_r", vmin=-lim, vmax=lim)
    if np.nanmin(Z) < 0 < np.nanmax(Z):
        ax.contour(xs, ys, np.ma.masked_invalid(Z), levels=[0.0], colors="k", linewidths=1.2)
    what = f"({noms[0]} - {noms[1]}) / {noms[1]}, {metric}"
    over = _over(rest, int(per.max()))
    fig.colorbar(mesh, ax=ax, label=f"{over} of {what}" if over else what)
    if over and (count[per > 0] != per.max()).any():
        for (j, i), c in np.ndenumerate(count):  # a cell with fewer finished points says so
            if per[j, i]:
                ax.text(xs[i], ys[j], str(c), ha="center", va="center", fontsize=7)
    for c, setter in zip(axes, (ax.set_xscale, ax.set_yscale)):
        v = df[c].to_numpy(dtype=float)
        if v.min() > 0 and v.max() / v.min() >= 10:
            setter("log")
    ax.set_xlabel(_label(axes[0]))
    ax.set_ylabel(_label(axes[1]))
    ax.set_title(f"{LABELS.get(noms[0], noms[0])} wins where blue")


def _scatter(ax, df, axes, metric: str, noms, rest: list[str]) -> None:
    vals = np.column_stack([df[f"{n}.{metric}"].to_numpy(dtype=float) for n in noms])
    ok = np.isfinite(vals).all(axis=1)
    winner = np.argmin(np.where(np.isfinite(vals), vals, np.inf), axis=1)
    for k, n in enumerate(noms):
        m = ok & (winner == k)
        ax.scatter(df[axes[0]][m], df[axes[1]][m], s=10, color=f"C{k}",
                   label=f"{LABELS.get(n, n)} smaller ({m.sum()} of {ok.sum()})")
    ax.set_xlabel(_label(axes[0]))
    ax.set_ylabel(_label(axes[1]))
    varying = f"; every point, {', '.join(rest)} varying" if rest else ""
    ax.set_title(f"smaller {metric}{varying}", fontsize=9 if rest else None)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
