"""The paper's experiment end to end (``sasaki paper``, ``sasaki simulate``).

For each nominal of the scenario: solve its boundary-value problem
(:func:`sasaki.solve_bvp`), simulate the closed loop tracking it
(:func:`sasaki.tracking.simulate`), then write into ``out``:

``summary.json``
    ``{"quintic_tension": {...}, "cubic": {...}, "scenario": ..., "versions": ...,
    "nominal_solutions": ...}``: per nominal the keys of
    :data:`sasaki.tracking.SUMMARY_KEYS`.
``summary.md``
    The same as a table, with the paper's qualitative claims checked.
``tracking.npz``, ``tracking_<nominal>.csv``
    Per-sample results (times, J-norms, error and input vectors).
``nominal_<nominal>.npz``
    The boundary-value solutions (:meth:`BVPSolution.save`).
``tracking_errors.{png,pdf}``, ``weighted_L2.{png,pdf}``
    The paper's figure (:mod:`sasaki.plot`).

Every file is written atomically (:mod:`sasaki.fileio`), so an interrupted
run never leaves a half-written file.
"""
from __future__ import annotations

import io
import json
import platform
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from .fileio import write_text, write_via
from .scenario import NOMINALS, Scenario
from .tracking import SUMMARY_KEYS, TrackingResult, simulate

__all__ = ["run", "plan", "paper_claims", "versions"]


def versions() -> dict[str, str]:
    """Software versions recorded with every result."""
    import scipy

    import sasaki

    return {
        "sasaki": sasaki.__version__,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
    }


def plan(scenario: Scenario, nominal: str, backend: str = "auto"):
    """Solve the boundary-value problem of ``nominal`` for ``scenario``.

    Returns a :class:`sasaki.bvp.BVPSolution` (layout of its family's system).
    """
    from .bvp import solve_bvp

    return solve_bvp(NOMINALS[nominal][0], **scenario.bvp_data(nominal))


def paper_claims(summary: dict) -> list[tuple[str, bool, str]]:
    """The paper's statements about its figure, checked on ``summary``.

    Returns ``(claim, holds, numbers)`` triples; needs both nominals.
    """
    q, c = summary["quintic_tension"], summary["cubic"]
    out = []

    def rel(a, b):
        return abs(a - b) / max(abs(a), abs(b))

    out.append(
        (
            "the quintic in tension has the smaller final cumulative L2 of u",
            q["u_L2_J"] < c["u_L2_J"],
            f"{q['u_L2_J']:.6g} vs {c['u_L2_J']:.6g}",
        )
    )
    out.append(
        (
            "the quintic in tension has the smaller final cumulative L2 of M",
            q["M_L2_J"] < c["M_L2_J"],
            f"{q['M_L2_J']:.6g} vs {c['M_L2_J']:.6g}",
        )
    )
    out.append(
        (
            "the quintic in tension gives a slightly smaller torque tracking error (max, final)",
            q["max_etau_J"] <= c["max_etau_J"] and q["final_etau_J"] < c["final_etau_J"],
            f"max {q['max_etau_J']:.6g} vs {c['max_etau_J']:.6g}, "
            f"final {q['final_etau_J']:.6g} vs {c['final_etau_J']:.6g}",
        )
    )
    out.append(
        (
            "the attitude tracking error is roughly the same (final values within 10 %)",
            rel(q["final_eR_J"], c["final_eR_J"]) < 0.1,
            f"final {q['final_eR_J']:.6g} vs {c['final_eR_J']:.6g}",
        )
    )
    return out


def _markdown(scenario: Scenario, summary: dict, claims) -> str:
    noms = [n for n in scenario.nominals]
    lines = [
        f"# Tracking experiment `{scenario.name}`",
        "",
        scenario.description,
        "",
        "All norms are J-norms, |v|_J = sqrt(v^T J v); L2 values are "
        "(int_0^T |.|_J^2 dt)^(1/2).",
        "",
        "| quantity | " + " | ".join(noms) + " |",
        "|---|" + "---|" * len(noms),
    ]
    for k in SUMMARY_KEYS:
        lines.append(f"| `{k}` | " + " | ".join(f"{summary[n][k]:.6g}" for n in noms) + " |")
    if claims:
        lines += ["", "## The paper's claims", "", "| claim | holds | numbers |", "|---|---|---|"]
        for text, ok, nums in claims:
            lines.append(f"| {text} | {'yes' if ok else 'NO'} | {nums} |")
    return "\n".join(lines) + "\n"


def _csv(res: TrackingResult) -> str:
    cols = {"t": res.t}
    for k in ("eR", "eOmega", "etau", "u", "M", "u_L2", "M_L2"):
        cols[f"{k}_J"] = res.norms[k]
    for k in ("eR", "eOmega", "etau", "tau_d", "M", "u"):
        for i, ax in enumerate("xyz"):
            cols[f"{k}_{ax}"] = res.outputs[k][:, i]
    buf = io.StringIO()
    buf.write(",".join(cols) + "\n")
    np.savetxt(buf, np.column_stack(list(cols.values())), delimiter=",", fmt="%.17g")
    return buf.getvalue()


def run(
    scenario: Scenario,
    out: str | Path | None,
    *,
    plots: bool = True,
    backend: str = "auto",
    progress: Callable[[str], None] | None = None,
) -> dict:
    """Run ``scenario`` (both boundary problems, both simulations) and write ``out``.

    ``out=None`` computes without writing anything (the benchmark's timing).
    Returns the summary dict that ``summary.json`` holds.
    """
    say = progress or (lambda msg: None)
    t0 = time.perf_counter()
    results: dict[str, TrackingResult] = {}
    solutions = {}
    for nominal in scenario.nominals:
        say(f"solving the {nominal} boundary problem")
        sol = plan(scenario, nominal, backend)
        solutions[nominal] = sol
        say(f"  {sol.iterations} Newton iterations, residual {sol.residual_history[-1]:.2e}")
        say(f"simulating tracking of the {nominal} nominal")
        results[nominal] = simulate(scenario, nominal, sol.y0, backend)
    summary: dict = {n: results[n].summary() for n in scenario.nominals}
    summary["nominal_solutions"] = {
        n: {
            "problem": NOMINALS[n][0],
            "iterations": int(s.iterations),
            "residual": float(s.residual_history[-1]),
            "cost": float(s.cost),
            "y0": np.asarray(s.y0).tolist(),
        }
        for n, s in solutions.items()
    }
    summary["saturation_switches"] = {n: list(map(float, r.switches)) for n, r in results.items()}
    summary["scenario"] = scenario.to_dict()
    summary["versions"] = versions()
    claims = paper_claims(summary) if {"quintic_tension", "cubic"} <= set(scenario.nominals) else []
    summary["paper_claims"] = [{"claim": c, "holds": ok, "numbers": s} for c, ok, s in claims]
    summary["compute_seconds"] = time.perf_counter() - t0
    if out is None:
        return summary
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    say(f"writing {out}")
    arrays = {}
    for n, r in results.items():
        arrays[f"{n}/t"] = r.t
        arrays[f"{n}/states"] = r.states
        for k, v in r.outputs.items():
            arrays[f"{n}/{k}"] = v
        for k, v in r.norms.items():
            arrays[f"{n}/{k}_J"] = v
        write_text(out / f"tracking_{n}.csv", _csv(r))
        solutions[n].save(out / f"nominal_{n}.npz")
    write_via(out / "tracking.npz", lambda tmp: np.savez_compressed(tmp, **arrays))
    if plots:
        from . import plot

        say("plotting")
        plot.figures(results, out)
    write_text(out / "summary.md", _markdown(scenario, summary, claims))
    # summary.json last: its presence means the run completed
    write_text(out / "summary.json", json.dumps(summary, indent=2, sort_keys=False) + "\n")
    return summary


def progress_printer(quiet: bool) -> Callable[[str], None] | None:
    """Progress lines on stderr when it is a terminal and not ``quiet``."""
    if quiet or not sys.stderr.isatty():
        return None
    t0 = time.perf_counter()
    return lambda msg: print(f"[{time.perf_counter() - t0:6.2f} s] {msg}", file=sys.stderr)
