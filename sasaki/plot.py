"""The paper's figure ("Numerical Simulations", Figure fig:sims), from results.

``tracking_errors.{png,pdf}``: the J-norms of e_R, e_Omega and e_tau over
time, one panel each, every nominal in each panel.  ``weighted_L2.{png,pdf}``:
the cumulative weighted L2 norms of the proxy input u and of the actuator
command M, final values in the legend.  :func:`spline_figure`: a spline's
body axes on the unit sphere and its jets against time (``sasaki plan
--waypoints``).  matplotlib is imported here only,
with the non-interactive Agg backend, so computing never needs a display.
"""
from __future__ import annotations

import functools
from pathlib import Path
from typing import Any

from .fileio import write_via
from .tracking import TrackingResult

__all__ = ["figures", "tension_figure", "spline_figure", "LABELS", "JNORM_UNITS", "metric_label"]

#: legend label of each nominal
LABELS = {"natural_quintic_tension": "natural quintic in tension", "cubic": "Riemannian cubic",
          "min_command": "minimum command"}
#: a J-norm |v|_J = (v^T J v)^(1/2) carries the unit of v times that of J^(1/2)
_SQRT_J = r"(kg m$^2$)$^{1/2}$"
#: the unit of each J-norm (matplotlib mathtext), with J in kg m^2 and a unitless
#: actuator gain K (so M is in N m, as tau); ``u_L2``/``M_L2`` are (int_0^t |.|_J^2 ds)^(1/2)
JNORM_UNITS = {
    "eR": _SQRT_J,
    "eOmega": "rad/s " + _SQRT_J,
    "etau": "N m " + _SQRT_J,
    "u": r"rad/s$^3$ " + _SQRT_J,
    "M": "N m " + _SQRT_J,
    "u_L2": r"rad/s$^{5/2}$ " + _SQRT_J,
    "M_L2": r"N m s$^{1/2}$ " + _SQRT_J,
}


_SQRT_M = r"kg$^{1/2}$"
#: the units of the I-norms of an SE(3) run's error parts (each with its block of I:
#: kg m^2 for the attitude parts, kg for the position parts); the six-entry u and M
#: mix units, so their L2 norms carry none
INORM_UNITS = {
    "eR": _SQRT_J, "eOmega": "rad/s " + _SQRT_J, "etau": "N m " + _SQRT_J,
    "ep": "m " + _SQRT_M, "eV": "m/s " + _SQRT_M, "eforce": "N " + _SQRT_M,
}
_SE3_PANELS = (
    (("eR", r"$\|e_R\|_I$"), ("eOmega", r"$\|e_\Omega\|_I$"), ("etau", r"$\|e_\tau\|_I$")),
    (("ep", r"$\|e_p\|_I$"), ("eV", r"$\|e_V\|_I$"), ("eforce", r"$\|e_f\|_I$")),
)


def metric_label(metric: str) -> str:
    """An axis label for a per-nominal metric (``"u_L2_J"``, ``"max_etau_J"``, ...):
    its name and the unit of its J-norm (:data:`JNORM_UNITS`), else the name alone."""
    key = metric.removesuffix("_J")
    for prefix in ("max_", "final_"):
        key = key.removeprefix(prefix)
    unit = JNORM_UNITS.get(key) if metric.endswith("_J") else None
    return f"{metric} ({unit})" if unit else metric


_STYLE = {"natural_quintic_tension": {"color": "C0"},
          "cubic": {"color": "C3", "linestyle": "--"},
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


def _error_panel(ax, results: dict[str, TrackingResult], key: str, label: str) -> None:
    """One panel: the norm ``key`` of every nominal's run against time."""
    for n, r in results.items():
        ax.plot(r.t, r.norms[key], label=LABELS.get(n, n), **_STYLE.get(n, {}))
    ax.set_xlabel("t (s)")
    ax.set_ylabel(label)
    ax.grid(alpha=0.3)


def _se3_errors(results: dict[str, TrackingResult], plt) -> Any:
    """The tracking errors of SE(3) runs: the attitude parts above, the position parts
    below, each an I-norm with its block of I."""
    fig, axes = plt.subplots(2, 3, figsize=(12, 6.4), constrained_layout=True)
    for row, panels in zip(axes, _SE3_PANELS):
        for ax, (key, label) in zip(row, panels):
            _error_panel(ax, results, key, f"{label} ({INORM_UNITS[key]})")
    axes[0][0].legend()
    fig.suptitle("Tracking errors on SE(3): attitude (top), position (bottom); I-norms")
    return fig


def figures(results: dict[str, TrackingResult], out: str | Path) -> list[Path]:
    """Write both figures into ``out``; returns the paths written (on SE(3) the
    tracking errors in attitude and in position, :func:`_se3_errors`)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out)
    written: list[Path] = []
    se3 = any(r.scenario.group == "SE3" for r in results.values())
    if se3:
        fig = _se3_errors(results, plt)
        written += _save(fig, out / "tracking_errors")
        plt.close(fig)
        return written + _l2_figure(results, out, plt, "I")
    panels = (
        ("eR", r"$\|e_R\|_J$"),
        ("eOmega", r"$\|e_\Omega\|_J$"),
        ("etau", r"$\|e_\tau\|_J$"),
    )
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.4), constrained_layout=True)
    for ax, (key, label) in zip(axes, panels):
        _error_panel(ax, results, key, f"{label} ({JNORM_UNITS[key]})")
    axes[0].legend()
    fig.suptitle("Tracking errors (J-norm)")
    written += _save(fig, out / "tracking_errors")
    plt.close(fig)
    return written + _l2_figure(results, out, plt, "J")


def _l2_figure(results: dict[str, TrackingResult], out: Path, plt, norm: str) -> list[Path]:
    """``weighted_L2.{png,pdf}``: the cumulative weighted L2 norms of u and M (``norm``
    ``"J"``, or ``"I"`` on SE(3), whose six entries mix units: no unit shown)."""
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6), constrained_layout=True)
    for ax, (key, label) in zip(
        axes,
        (
            ("u_L2", rf"$(\int_0^t \|u\|_{norm}^2\,ds)^{{1/2}}$"),
            ("M_L2", rf"$(\int_0^t \|M\|_{norm}^2\,ds)^{{1/2}}$"),
        ),
    ):
        for n, r in results.items():
            final = float(r.norms[key][-1])
            ax.plot(r.t, r.norms[key], label=f"{LABELS.get(n, n)}: {final:.4f}",
                    **_STYLE.get(n, {}))
        ax.set_xlabel("t (s)")
        ax.set_ylabel(f"{label} ({JNORM_UNITS[key]})" if norm == "J" else label)
        ax.grid(alpha=0.3)
        ax.legend(title="final value")
    axes[0].set_title("proxy input u")
    axes[1].set_title("actuator command M")
    written = _save(fig, out / "weighted_L2")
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
    ax.set_ylabel(r"feed-forward $\frac{1}{2}\int\|M\|_J^2$ / the minimum-command optimum's")
    ax.legend(fontsize=7)
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    return _save(fig, Path(out) / "tension_ratio")


#: samples per segment in :func:`spline_figure`
_SEGMENT_SAMPLES = 120
_AXIS_COLORS = ("C3", "C2", "C0")  # body x, y, z: the usual red, green, blue


def _segment_states(sol):
    """``(t, states)`` of every segment in turn, each from its start to its own end
    state (``sol.finals``), so a jump at a knot is drawn as a vertical step."""
    import numpy as np

    ts, ys = [], []
    for i in range(len(sol.knots) - 1):
        t = np.linspace(sol.knots[i], sol.knots[i + 1], _SEGMENT_SAMPLES)
        y = sol(t[:-1])
        ts.append(t)
        ys.append(np.vstack([y, sol.finals[i]]))
    return np.concatenate(ts), np.concatenate(ys)


def _unit_sphere(ax) -> None:
    import numpy as np

    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 37), np.linspace(0, np.pi, 19))
    ax.plot_wireframe(np.cos(u) * np.sin(v), np.sin(u) * np.sin(v), np.cos(v),
                      color="0.85", linewidth=0.4)
    ax.set_box_aspect((1, 1, 1))
    for lim, ticks in ((ax.set_xlim, ax.set_xticks), (ax.set_ylim, ax.set_yticks),
                       (ax.set_zlim, ax.set_zticks)):
        lim(-1, 1)
        ticks([-1, 0, 1])
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_zlabel("z")


def spline_figure(sol, stem: str | Path, title: str | None = None) -> list[Path]:
    """``<stem>.{png,pdf}``: a spline (:class:`sasaki.spline.SplineSolution`).

    Left: the traces of the body axes ``R(t) e_x, R(t) e_y, R(t) e_z`` on the
    unit sphere, the waypoints ``R_i e_k`` marked.  Right: ``|Omega| = |W0|``,
    ``|W1|`` and ``|W2|`` (Euclidean) against time, with a line at every knot;
    the top jet of a cubic (W2) jumps at the knots.  Returns the paths written.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from .layouts import slices

    t, Y = _segment_states(sol)
    sl = slices(sol.system_name)
    R = Y[:, sl["R"]].reshape(-1, 3, 3)
    fig = plt.figure(figsize=(11, 5.2), constrained_layout=True)
    grid = fig.add_gridspec(3, 2, width_ratios=(1.1, 1))
    ax = fig.add_subplot(grid[:, 0], projection="3d")
    _unit_sphere(ax)
    for k, (name, color) in enumerate(zip("xyz", _AXIS_COLORS)):
        ax.plot(*R[:, :, k].T, color=color, linewidth=1.4, label=f"body {name} axis")
        ax.scatter(*sol.waypoints[:, :, k].T, color=color, edgecolor="k", s=28, depthshade=False)
    ax.legend(loc="upper left", fontsize=8, title="dots: waypoints", title_fontsize=8)
    panels = (("W0", r"$\|\Omega\|$ (rad/s)"), ("W1", r"$\|W_1\|$ (rad/s$^2$)"),
              ("W2", r"$\|W_2\|$ (rad/s$^3$)"))
    for row, (f, label) in enumerate(panels):
        a = fig.add_subplot(grid[row, 1])
        a.plot(t, np.linalg.norm(Y[:, sl[f]], axis=1), color="k", linewidth=1.2)
        for tk in sol.knots:
            a.axvline(tk, color="0.6", linestyle=":", linewidth=0.9)
        a.set_ylabel(label)
        a.grid(alpha=0.3)
        if row < 2:
            a.tick_params(labelbottom=False)
    a.set_xlabel("t (s)")
    fig.suptitle(title or f"{sol.problem} spline through {len(sol.knots)} waypoints "
                 f"(cost {sol.cost:.6g}; dotted: knots)")
    paths = _save(fig, Path(stem))
    plt.close(fig)
    return paths
