"""The paper's figure ("Numerical Simulations", Figure fig:sims), from results.

``tracking_errors.{png,pdf}``: the J-norms of e_R, e_Omega and e_tau over
time, one panel each, every nominal in each panel.  ``weighted_L2.{png,pdf}``:
the cumulative weighted L2 norms of the proxy input u and of the actuator
command M, final values in the legend.  matplotlib is imported here only,
with the non-interactive Agg backend, so computing never needs a display.
"""
from __future__ import annotations

import functools
from pathlib import Path

from .fileio import write_via
from .tracking import TrackingResult

__all__ = ["figures", "tension_figure", "LABELS"]

#: legend label of each nominal
LABELS = {"quintic_tension": "natural quintic in tension", "cubic": "Riemannian cubic",
          "min_command": "minimum command"}
_STYLE = {"quintic_tension": {"color": "C0"}, "cubic": {"color": "C3", "linestyle": "--"},
          "min_command": {"color": "C2", "linestyle": ":"}}


def _save(fig, stem: Path) -> list[Path]:
    paths = []
    for ext in ("png", "pdf"):
        # fixed metadata: the same results give the same files
        meta = {"Software": None} if ext == "png" else {"Creator": None, "Producer": None,
                                                         "CreationDate": None}
        p = stem.with_suffix("." + ext)
        write_via(p, functools.partial(fig.savefig, format=ext, dpi=150, metadata=meta))
        paths.append(p)
    return paths


def figures(results: dict[str, TrackingResult], out: str | Path) -> list[Path]:
    """Write both figures into ``out``; returns the paths written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out)
    written: list[Path] = []
    panels = (
        ("eR", r"$\|e_R\|_J$"),
        ("eOmega", r"$\|e_\Omega\|_J$ (rad/s)"),
        ("etau", r"$\|e_\tau\|_J$ (N m)"),
    )
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.4), constrained_layout=True)
    for ax, (key, label) in zip(axes, panels):
        for n, r in results.items():
            ax.plot(r.t, r.norms[key], label=LABELS.get(n, n), **_STYLE.get(n, {}))
        ax.set_xlabel("t (s)")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend()
    fig.suptitle("Tracking errors (J-norm)")
    written += _save(fig, out / "tracking_errors")
    plt.close(fig)

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6), constrained_layout=True)
    for ax, (key, label) in zip(
        axes,
        (
            ("u_L2", r"$(\int_0^t \|u\|_J^2\,ds)^{1/2}$"),
            ("M_L2", r"$(\int_0^t \|M\|_J^2\,ds)^{1/2}$"),
        ),
    ):
        for n, r in results.items():
            final = float(r.norms[key][-1])
            ax.plot(r.t, r.norms[key], label=f"{LABELS.get(n, n)}: {final:.4f}",
                    **_STYLE.get(n, {}))
        ax.set_xlabel("t (s)")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.legend(title="final value")
    axes[0].set_title("proxy input u")
    axes[1].set_title("actuator command M")
    written += _save(fig, out / "weighted_L2")
    plt.close(fig)
    return written


def tension_figure(rows: list[dict], out: Path) -> list[Path]:
    """``tension_ratio.{png,pdf}``: the natural quintic's feed-forward cost over the
    minimum-command optimum against ``eps2`` (at the best ``eps1``), one curve per
    actuator time constant ``C`` (:func:`sasaki.optimum.tension_study`)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for r in rows:
        e2, ratio = zip(*[(a, b) for a, b in r["curve"] if b < float("inf")])
        line, = ax.plot(e2, ratio, label=f"C = {r['C']:g} (best {r['ratio']:.3f} at "
                        f"eps1 = {r['eps1']:g}, eps2 = {r['eps2']:.3g})")
        ax.plot([r["eps2"]], [r["ratio"]], "o", color=line.get_color())
    ax.axvline(0.5, color="0.6", linestyle=":", label="the paper's eps2 = 0.5")
    ax.set_xscale("log")
    ax.axhline(1.0, color="0.3", linewidth=0.8)
    ax.set_xlabel("eps2 (at the best eps1)")
    ax.set_ylabel("feed-forward cost / minimum-command optimum")
    ax.legend(fontsize=7)
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    return _save(fig, Path(out) / "tension_ratio")
