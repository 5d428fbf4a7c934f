"""Figures of a sweep (``sasaki sweep plot DIR``), PNG and PDF like the paper's.

* two grid axes: a heat map of the relative difference of one metric
  between two nominals, ``(a - b) / b``, with its zero contour (where the
  winner changes);
* one grid axis: the metric of every nominal against it;
* random samples, two axes: the same heat map over ``bins x bins`` equal-width
  bins of the two axes' ranges (default 8 x 8; equal in log10, and drawn on a
  log scale, on an axis the spec samples log-spaced), a bin the median of its
  points, every bin's count shown when the counts differ, an empty bin blank;
  ``kind="scatter"`` instead draws every point, coloured by the nominal with
  the smaller metric.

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

from ..errors import InputError
from ..plot import LABELS, _save, metric_label
from ..scenario_schema import nominal_name
from .spec import axis_unit
from .store import load

__all__ = ["plot", "figure", "parse_where", "check_bins", "BINS", "MAX_BINS", "KINDS"]

#: the figures over two axes (``figure(kind=)``, ``sasaki sweep plot --kind``)
KINDS = ("heat", "scatter")
#: the default bins per axis of a random design's heat map: 64 cells, about 30 points a
#: cell for a study's 2048
BINS = 8
#: the most bins per axis (a finer heat map has a point or none per cell)
MAX_BINS = 100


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
         where: dict[str, float] | None = None, *, kind: str | None = None,
         bins: int | str | None = None) -> list[Path]:
    """Draw the sweep in ``out`` (:func:`figure`) and return the files written
    (``<stem>.{png,pdf}``; ``stem`` default ``DIR/sweep_<metric>``)."""
    import matplotlib.pyplot as plt

    if metric is None:
        metric = default_metric(load(out).attrs["manifest"]["spec"])
    fig = figure(out, metric, nominals, axes, where, kind=kind, bins=bins)
    try:
        return _save(fig, Path(stem) if stem else Path(out) / f"sweep_{metric}")
    finally:
        plt.close(fig)


def figure(out: str | Path, metric: str | None = None, nominals: tuple[str, str] | None = None,
           axes: tuple[str, ...] | None = None, where: dict[str, float] | None = None, *,
           kind: str | None = None, bins: int | str | None = None):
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
    kind : {"heat", "scatter"}, optional
        Over two axes: ``"heat"`` (the default) a heat map, of the grid's cells or, for
        random samples, of ``bins x bins`` equal-width bins; ``"scatter"`` every point.
    bins : int, optional
        Bins per axis of a random design's heat map (default :data:`BINS`).

    Raises
    ------
    ValueError
        An unknown axis, metric or nominal, or a ``where`` that no point meets;
        :class:`~sasaki.errors.InputError` a ``kind`` or ``bins`` it does not take.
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
    kind, nbins = _kind(kind, bins, len(axes), "grid" in doc)
    if kind == "heat" and len(noms) != 2:
        raise ValueError(f"a heat map compares two nominals, got {list(noms)}")
    df = _where(df, where, axes)
    rest = [a for a in spec_axes if a not in axes and a not in where and df[a].nunique() > 1]
    fig, ax = plt.subplots(figsize=(6.4, 4.8), constrained_layout=True)
    if len(axes) == 1:
        _curves(ax, df, axes[0], metric, doc["nominals"], rest)
    elif kind == "scatter":
        _scatter(ax, df, axes, metric, doc["nominals"], rest)
    elif "grid" in doc:
        _heat_map(fig, ax, df, axes, metric, noms, rest)
    else:
        _binned(fig, ax, df, axes, metric, noms, rest, nbins,
                (_sampled_log(doc, axes[0]), _sampled_log(doc, axes[1])))
    if where:
        fixed = ", ".join(f"{a} = {v:g}" for a, v in where.items())
        ax.set_title(f"{ax.get_title()}; {fixed}" if ax.get_title() else fixed, fontsize=9)
    return fig


def _kind(kind: str | None, bins: int | str | None, naxes: int,
          grid: bool) -> tuple[str | None, int]:
    """The figure's kind (None: curves over one axis) and its bins per axis, checked."""
    if kind not in (None, *KINDS):
        raise InputError(f"--kind {kind}: give one of {', '.join(KINDS)}")
    if naxes == 1:
        kind = None
    kind = kind or ("heat" if naxes == 2 else None)
    if bins is not None and (kind != "heat" or grid):
        drawn = {"heat": "a grid's heat map", "scatter": "a scatter", None: "curves"}[kind]
        raise InputError(f"--bins {bins}: only the heat map of random samples has bins, "
                         f"this figure is {drawn}; drop --bins")
    return kind, (BINS if bins is None else check_bins(bins))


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


def _log_axis(v: np.ndarray) -> bool:
    """A grid axis drawn on a log scale: positive and spanning a decade or more."""
    return bool(v.min() > 0 and v.max() / v.min() >= 10)


def _sampled_log(doc: dict, axis: str) -> bool:
    """A random axis drawn (and binned) on a log scale: the spec samples it log-spaced
    (``spacing = "log"``); an axis sampled evenly from near 0 stays linear."""
    spec = doc.get("random", {}).get("axes", {}).get(axis)
    return isinstance(spec, dict) and spec.get("spacing") == "log"


def _bins(v: np.ndarray, bins: int, log: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``bins`` equal-width bins over the range of ``v`` (equal in ``log10 v`` if ``log``):
    the edges, shape=[bins + 1], their centres, shape=[bins], and each value's bin.

    A bin is ``(lo, hi]``, the first ``[lo, hi]`` (``pandas.cut``'s convention)."""
    x = np.log10(v) if log else v
    lo, hi = float(x.min()), float(x.max())
    if hi == lo:  # one value: a bin of unit width around it
        lo, hi = lo - 0.5, hi + 0.5
    edges = np.linspace(lo, hi, bins + 1)
    which = np.digitize(x, edges[1:-1], right=True)
    mid = (edges[:-1] + edges[1:]) / 2
    return (10.0 ** edges, 10.0 ** mid, which) if log else (edges, mid, which)


def check_bins(bins: object) -> int:
    """``bins`` as a count of bins per axis (1 to :data:`MAX_BINS`); an
    :class:`~sasaki.errors.InputError` names a value that is not one."""
    try:
        n = int(str(bins)) if not isinstance(bins, bool) else None
    except ValueError:
        n = None
    if n is None or not 1 <= n <= MAX_BINS:
        raise InputError(f"--bins {bins}: give a whole number of bins per axis from 1 to "
                         f"{MAX_BINS}, e.g. --bins 8")
    return n


def _rel(df, metric: str, noms) -> np.ndarray:
    """``(a - b) / b`` of ``metric`` between the two nominals, per row."""
    a, b = (df[f"{n}.{metric}"].to_numpy(dtype=float) for n in noms)
    rel: np.ndarray = (a - b) / b
    return rel


def _heat_map(fig, ax, df, axes, metric: str, noms, rest: list[str]) -> None:
    """Grid axes: a cell per pair of values, the median over the axes not drawn."""
    xs, ys, ix, iy = _cells(df, axes)
    Z, count, per = _cell_medians(_rel(df, metric, noms), ix, iy, len(xs), len(ys))
    over = _over(rest, int(per.max()))
    show = bool(over) and bool((count[per > 0] != per.max()).any())
    _paint(fig, ax, (xs, ys), (xs, ys), Z, count if show else None, per,
           f"{over} of {_what(noms, metric)}" if over else _what(noms, metric), "nearest")
    _finish(ax, axes, noms, tuple(_log_axis(df[c].to_numpy(dtype=float)) for c in axes))


def _binned(fig, ax, df, axes, metric: str, noms, rest: list[str], bins: int,
            log: tuple[bool, bool]) -> None:
    """Random samples: ``bins x bins`` equal-width bins over the two axes (:func:`_bins`;
    ``log`` per axis), a bin the median of its finished points; every bin's count when
    they differ."""
    (ex, cx, ix), (ey, cy, iy) = (_bins(df[c].to_numpy(dtype=float), bins, lg)
                                  for c, lg in zip(axes, log))
    Z, count, per = _cell_medians(_rel(df, metric, noms), ix, iy, bins, bins)
    filled = count[per > 0]
    # a study's many axes would not fit beside the colour bar: their count instead
    vary = (f"; {', '.join(rest)} varying" if len(rest) <= 3 else
            f"; {len(rest)} other axes varying" if rest else "")
    over = (f"median of a bin's {filled.min()}-{filled.max()} points{vary}"
            if filled.size and filled.max() > 1 else "")
    show = bool(filled.size) and bool((filled != filled.max()).any())
    _paint(fig, ax, (ex, ey), (cx, cy), Z, count if show else None, per,
           f"{_what(noms, metric)}\n{over}" if over else _what(noms, metric), "flat")
    _finish(ax, axes, noms, log)


def _cell_medians(rel: np.ndarray, ix: np.ndarray, iy: np.ndarray, nx: int,
                  ny: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per cell (rows y, columns x) the median of the finite ``rel``, the count of
    those, and the count of every point (failed ones included), each shape=[ny, nx]."""
    cell = iy * nx + ix
    med, count = _median(rel, cell, nx * ny)
    per = np.bincount(cell, minlength=nx * ny)
    return med.reshape(ny, nx), count.reshape(ny, nx), per.reshape(ny, nx)


def _what(noms, metric: str) -> str:
    return f"({noms[0]} - {noms[1]}) / {noms[1]}, {metric}"


def _paint(fig, ax, mesh_xy, centres, Z, count, per, label: str, shading: str) -> None:
    """The cells ``Z`` on a colour scale symmetric about 0 with its zero contour (drawn
    through the ``centres``), the colour bar, and ``count`` in every cell with points."""
    lim = np.nanmax(np.abs(Z)) if np.isfinite(Z).any() else 1.0
    mesh = ax.pcolormesh(*mesh_xy, np.ma.masked_invalid(Z), shading=shading, cmap="RdBu_r",
                         vmin=-lim, vmax=lim)
    if np.nanmin(Z) < 0 < np.nanmax(Z):
        ax.contour(*centres, np.ma.masked_invalid(Z), levels=[0.0], colors="k",
                   linewidths=1.2)
    fig.colorbar(mesh, ax=ax, label=label)
    if count is not None:
        xs, ys = centres
        for (j, i), c in np.ndenumerate(count):  # a cell with fewer finished points says so
            if per[j, i]:
                ax.text(xs[i], ys[j], str(c), ha="center", va="center", fontsize=7)


def _finish(ax, axes, noms, log) -> None:
    """Log scales where ``log`` says, the axes' labels and the title."""
    for lg, setter in zip(log, (ax.set_xscale, ax.set_yscale)):
        if lg:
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
