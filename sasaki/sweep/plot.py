"""Figures of a sweep (``sasaki sweep plot DIR``), PNG and PDF like the paper's.

* two grid axes: a heat map of the relative difference of one metric
  between two nominals, ``(a - b) / b``, with its zero contour (where the
  winner changes);
* one grid axis: the metric of every nominal against it;
* random samples: a scatter over two axes, coloured by the nominal with the
  smaller metric.

Failed points are left out (a blank cell, a gap in a curve, no dot).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..plot import LABELS, _save
from .store import load

__all__ = ["plot"]


def plot(out: str | Path, metric: str = "u_L2_J", nominals: tuple[str, str] | None = None,
         axes: tuple[str, ...] | None = None, stem: str | Path | None = None) -> list[Path]:
    """Draw the sweep in ``out`` and return the files written (``<stem>.{png,pdf}``).

    Parameters
    ----------
    metric : str
        A per-nominal column (e.g. ``"u_L2_J"``, ``"M_L2_J"``, ``"max_etau_J"``).
    nominals : (a, b), optional
        The two compared (default: the spec's first two).
    axes : tuple of str, optional
        The axes drawn (default: the spec's first two, or its one).
    stem : path, optional
        Default ``DIR/sweep_<metric>``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    df = load(out)
    doc = df.attrs["manifest"]["spec"]
    noms = tuple(nominals or doc["nominals"][:2])
    spec_axes = list(doc["grid"] if "grid" in doc else doc["random"]["axes"])
    axes = tuple(axes or spec_axes[:2])
    for a in (*axes, *(f"{n}.{metric}" for n in noms)):
        if a not in df.columns:
            raise ValueError(f"no column {a!r} in {out}; columns: {list(df.columns)}")
    fig, ax = plt.subplots(figsize=(6.4, 4.8), constrained_layout=True)
    if len(axes) == 1:
        _curves(ax, df, axes[0], metric, doc["nominals"])
    elif "grid" in doc:
        if len(noms) != 2:
            raise ValueError(f"a heat map compares two nominals, got {list(noms)}")
        _heat_map(fig, ax, df, axes, metric, noms)
    else:
        _scatter(ax, df, axes, metric, doc["nominals"])
    paths = _save(fig, Path(stem) if stem else Path(out) / f"sweep_{metric}")
    plt.close(fig)
    return paths


def _curves(ax, df, x: str, metric: str, noms) -> None:
    d = df.sort_values(x)
    for n in noms:
        ax.plot(d[x], d[f"{n}.{metric}"], marker="o", ms=3, label=LABELS.get(n, n))
    ax.set_xlabel(x)
    ax.set_ylabel(metric)
    ax.grid(alpha=0.3)
    ax.legend()


def _heat_map(fig, ax, df, axes, metric: str, noms) -> None:
    a, b = (df[f"{n}.{metric}"].to_numpy(dtype=float) for n in noms)
    rel = (a - b) / b
    xs, ys = (np.unique(df[c].to_numpy(dtype=float)) for c in axes)
    Z = np.full((len(ys), len(xs)), np.nan)
    ix = np.searchsorted(xs, df[axes[0]].to_numpy(dtype=float))
    iy = np.searchsorted(ys, df[axes[1]].to_numpy(dtype=float))
    Z[iy, ix] = rel
    lim = np.nanmax(np.abs(Z)) if np.isfinite(Z).any() else 1.0
    mesh = ax.pcolormesh(xs, ys, Z, shading="nearest", cmap="RdBu_r", vmin=-lim, vmax=lim)
    if np.nanmin(Z) < 0 < np.nanmax(Z):
        ax.contour(xs, ys, np.ma.masked_invalid(Z), levels=[0.0], colors="k", linewidths=1.2)
    fig.colorbar(mesh, ax=ax, label=f"({noms[0]} - {noms[1]}) / {noms[1]}, {metric}")
    for c, setter in zip(axes, (ax.set_xscale, ax.set_yscale)):
        v = df[c].to_numpy(dtype=float)
        if v.min() > 0 and v.max() / v.min() >= 10:
            setter("log")
    ax.set_xlabel(axes[0])
    ax.set_ylabel(axes[1])
    ax.set_title(f"{LABELS.get(noms[0], noms[0])} wins where blue")


def _scatter(ax, df, axes, metric: str, noms) -> None:
    vals = np.column_stack([df[f"{n}.{metric}"].to_numpy(dtype=float) for n in noms])
    ok = np.isfinite(vals).all(axis=1)
    winner = np.argmin(np.where(np.isfinite(vals), vals, np.inf), axis=1)
    for k, n in enumerate(noms):
        m = ok & (winner == k)
        ax.scatter(df[axes[0]][m], df[axes[1]][m], s=10, color=f"C{k}",
                   label=f"{LABELS.get(n, n)} smaller ({m.sum()} of {ok.sum()})")
    ax.set_xlabel(axes[0])
    ax.set_ylabel(axes[1])
    ax.set_title(f"smaller {metric}")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
