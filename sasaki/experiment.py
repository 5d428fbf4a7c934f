"""The paper's experiment end to end (``sasaki paper``, ``sasaki simulate``).

A scenario with ``[[maneuver.waypoints]]`` runs the same way with splines
as nominals (:func:`plan`); ``summary.json`` then also gives each spline's
knots and its largest top-jet jump.  :func:`write_spline` writes what
``sasaki plan --waypoints`` produces.

For each nominal of the scenario: solve its boundary-value problem
(:func:`sasaki.solve_bvp`), simulate the closed loop tracking it
(:func:`sasaki.tracking.simulate`), then write into ``out``:

``summary.json``
    ``{"natural_quintic_tension": {...}, "cubic": {...}, "scenario": ..., "versions": ...,
    "nominal_solutions": ...}``: per nominal the keys of
    :data:`sasaki.tracking.SUMMARY_KEYS`.
``summary.md``
    The same as a table, with the paper's qualitative claims checked.
``tracking.npz``, ``tracking_<nominal>.csv``
    Per-sample results (times, J-norms, error and input vectors; the CSV also
    the plant's attitude, body velocity and torque, see :func:`_csv`).  On
    SE(3) (``vehicle.group = "SE3"``) I-norms, the errors in attitude and
    position, and the plant's pose, twist and wrench (:func:`_csv_se3`); its
    table has the keys of :data:`sasaki.tracking.SE3_SUMMARY_KEYS` and no
    paper's claims.
``nominal_<nominal>.npz``
    The boundary-value solutions (:meth:`BVPSolution.save`).
``tracking_errors.{png,pdf}``, ``weighted_L2.{png,pdf}``
    The paper's figure (:mod:`sasaki.plot`).
``run.json``
    The manifest, written last: ``{"format": 1, "sasaki": <version>,
    "files": {<name>: <sha256 hex>}}`` for every file above that this run
    wrote.  A directory without it holds no complete run.

Every file is written atomically (:mod:`sasaki.fileio`), so an interrupted
run never leaves a half-written file.  The output location is checked
(:func:`prepare_out_dir`) before any computing.  A rerun into the same
directory first removes the previous ``run.json`` and ``summary.json`` (so
an interrupted rerun never looks complete), and at the end removes the files
of the previous manifest that it did not rewrite (if they are unchanged since).
Progress goes to the ``sasaki`` logger at INFO.
"""
from __future__ import annotations

import hashlib
import io
import json
import logging
import os
import platform
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from .errors import InputError, ScenarioError
from .fileio import write_text, write_via
from .scenario import NOMINALS, SPLINES, Scenario, nominal_name
from .scenario_schema import SE3_NOMINALS
from .tracking import TrackingResult, check_run, simulate, summary_keys

__all__ = [
    "run",
    "plan",
    "bound",
    "track",
    "spline_samples",
    "write_spline",
    "paper_claims",
    "versions",
    "OutputPathError",
    "prepare_out_dir",
    "check_out_file",
    "MANIFEST",
]

log = logging.getLogger("sasaki")

#: the manifest of a run directory (see the module doc)
MANIFEST = "run.json"
_MANIFEST_FORMAT = 1


class OutputPathError(InputError):
    """An output location that cannot be written (the message says why)."""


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


def plan(scenario: Scenario, nominal: str, backend: str = "auto", *,
         time_limit: float | None = None, initial=None):
    """Solve the boundary-value problem of ``nominal`` for ``scenario``.

    ``backend`` (``"auto" | "c" | "numpy"``) selects the generated code of
    the solve; ``time_limit`` (s) is the budget of the solves (default: the
    solver's), ``TimeoutError`` if none is left for the last.  Returns a
    :class:`sasaki.bvp.BVPSolution` (layout of its family's system); for a
    scenario with ``[[maneuver.waypoints]]`` a
    :class:`sasaki.spline.SplineSolution`, the spline of ``nominal``
    (:data:`sasaki.scenario.SPLINES`) through them.

    ``min_command`` is solved from the natural quintic in tension's curve
    (``initial``, its solution for this scenario; default: solved here): the
    optimum the quintic approximates, in its homotopy class (the same end data
    can have a lower stationary curve that turns the other way; the README's
    "Minimum command" section).  ``nominal`` is a name of
    :data:`sasaki.scenario.NOMINALS` (the old ``"quintic_tension"`` with a
    deprecation warning).
    """
    from .bvp import solve_bvp

    nominal = nominal_name(nominal, "plan")
    if scenario.group == "SE3" and nominal not in SE3_NOMINALS:
        raise ScenarioError(f"nominal {nominal!r} has no SE(3) closed loop; an SE(3) "
                            f"scenario's nominals are {sorted(SE3_NOMINALS)}")
    t0 = time.perf_counter()
    if nominal == "min_command" and initial is None and scenario.waypoints is None:
        initial = plan(scenario, "natural_quintic_tension", backend, time_limit=time_limit)
    limit: dict[str, Any] = {}  # time_limit= only when given: each solver keeps its own default
    if time_limit is not None:  # what the quintic's solve left of it
        limit["time_limit"] = time_limit - (time.perf_counter() - t0)
        if limit["time_limit"] <= 0:
            raise TimeoutError(f"the time budget of {time_limit:g} s was spent by the natural "
                               "quintic in tension's solve, min_command's initial curve")
    if scenario.waypoints is not None:
        from .spline import solve_spline

        return solve_spline(**scenario.spline_data(nominal), backend=backend, **limit)
    return solve_bvp(NOMINALS[nominal][0], **scenario.bvp_data(nominal), backend=backend,
                     initial=initial, **limit)


def bound(scenario: Scenario, backend: str = "auto", *, time_limit: float | None = None,
          initial=None):
    """The minimum-command boundary problem of ``scenario`` (on SO(3) or SE(3)), solved
    from the natural quintic in tension's curve and not tracked: the least feed-forward
    cost ``1/2 int |M|^2`` (the metric's norm) the actuator ``C wdot + w = K M`` allows
    between the scenario's end poses and velocities, in the quintic's homotopy class.

    ``initial`` is the quintic's solution for this scenario (default: solved here,
    :func:`plan`); ``time_limit`` (s) the budget of both solves.  Returns the
    :class:`sasaki.bvp.BVPSolution` of ``min_command``; its ``cost`` is compared with
    each nominal's ``feedforward_cost(C, K)`` (the same functional).
    """
    from .bvp import solve_bvp

    if scenario.waypoints is not None:
        raise ScenarioError(f"scenario {scenario.name!r} has maneuver.waypoints: the "
                            "minimum-command bound is a two-point boundary problem")
    t0 = time.perf_counter()
    if initial is None:
        initial = plan(scenario, "natural_quintic_tension", backend, time_limit=time_limit)
    limit: dict[str, Any] = {}
    if time_limit is not None:
        limit["time_limit"] = time_limit - (time.perf_counter() - t0)
        if limit["time_limit"] <= 0:
            raise TimeoutError(f"the time budget of {time_limit:g} s was spent by the natural "
                               "quintic in tension's solve, the bound's initial curve")
    return solve_bvp("min_command", **scenario.bvp_data("min_command"), backend=backend,
                     initial=initial, **limit)


def track(scenario: Scenario, nominal: str, sol, backend: str = "auto", *,
          time_limit: float | None = None) -> TrackingResult:
    """The closed loop of ``scenario`` tracking ``sol``, the :func:`plan` of ``nominal``
    (a spline's jets reset to the spline's at every knot, an SE(3) boundary solution's to it
    at :func:`sasaki.tracking.curve_resets`' knots), within ``time_limit``
    seconds (:func:`sasaki.tracking.simulate`)."""
    if scenario.waypoints is None and scenario.group == "SE3":  # reset to the planned curve
        return simulate(scenario, nominal, backend=backend, curve=sol, time_limit=time_limit)
    if scenario.waypoints is None:
        return simulate(scenario, nominal, sol.y0, backend, time_limit=time_limit)
    return simulate(scenario, nominal, backend=backend, spline=sol, time_limit=time_limit)


def spline_samples(sol, samples: int) -> tuple[list[str], np.ndarray]:
    """The CSV table of ``sasaki plan --waypoints``: ``samples`` uniform times on the
    spline's span (at a knot the right-hand state, as ``sol(t)`` gives it).

    Returns the column names (``t``, ``R00 .. R22`` row-major, then
    ``W0_x, W0_y, W0_z, ..`` up to the top jet) and the rows, shape=[samples, 1 + n].
    """
    from .layouts import LAYOUTS

    t = np.linspace(sol.knots[0], sol.knots[-1], samples)
    cols = ["t", *(f"R{i}{j}" for i in range(3) for j in range(3))]
    cols += [f"{f}_{ax}" for f, _ in LAYOUTS[sol.system_name][1:] for ax in "xyz"]
    return cols, np.column_stack([t, sol(t)])


def write_spline(sol, out: Path, stem: str, samples: int, plots: bool = True) -> list[Path]:
    """``<stem>.npz`` (:meth:`SplineSolution.save`), ``<stem>.csv``
    (:func:`spline_samples`) and, with ``plots``, ``<stem>.{png,pdf}``
    (:func:`sasaki.plot.spline_figure`) in ``out``, each written atomically."""
    written = [sol.save(out / f"{stem}.npz")]
    cols, rows = spline_samples(sol, samples)
    buf = io.StringIO()
    buf.write(",".join(cols) + "\n")
    np.savetxt(buf, rows, delimiter=",", fmt="%.17g")
    written.append(write_text(out / f"{stem}.csv", buf.getvalue()))
    if plots:
        from . import plot

        written += plot.spline_figure(sol, out / stem)
    return written


def _first_existing(path: Path) -> Path:
    """``path`` or its nearest existing ancestor."""
    for p in (path, *path.parents):
        if p.exists():
            return p
    return Path(".")  # pragma: no cover - a relative path whose cwd vanished


def _probe_writable(folder: Path) -> None:
    """Raise :class:`OutputPathError` unless a file can be created in ``folder``.

    The probe is an anonymous temporary file (gone when closed), so it leaves
    nothing behind, even when interrupted.
    """
    try:
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as e:
        raise OutputPathError(f"cannot write into {folder}: {e.strerror or e}") from None


def prepare_out_dir(out: str | os.PathLike) -> Path:
    """Check that ``out`` can be a result directory, create it, and return it.

    Raises :class:`OutputPathError` for the empty string, an existing
    non-directory, a path under a file, or a place where no file can be created.
    """
    if str(out).strip() == "":
        raise OutputPathError("the output directory is the empty string")
    out = Path(out)
    base = _first_existing(out)
    if not base.is_dir():
        what = "is not a directory" if base == out else f"is under {base}, which is not a directory"
        raise OutputPathError(f"output directory {out} {what}")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise OutputPathError(f"cannot create {out}: {e.strerror or e}") from None
    _probe_writable(out)
    return out


def check_out_file(path: str | os.PathLike) -> Path:
    """Check that the file ``path`` can be written (created or replaced) and return it.

    Nothing is created.  Raises :class:`OutputPathError` for the empty string,
    an existing directory, a path under a file, or a directory where no file
    can be created.
    """
    if str(path).strip() == "":
        raise OutputPathError("the output file is the empty string")
    path = Path(path)
    if path.is_dir():
        raise OutputPathError(f"output file {path} is a directory")
    base = _first_existing(path.parent)
    if not base.is_dir():
        raise OutputPathError(f"output file {path} is under {base}, which is not a directory")
    _probe_writable(base)
    return path


#: ``summary["paper_claims_tested_on"]``: the paper's scenario, or another
CLAIMS_ON_PAPER = "the paper's scenario"
CLAIMS_ON_OTHER = "this scenario (not the paper's)"


def is_paper(scenario: Scenario) -> bool:
    """Whether ``scenario`` is the paper's (:data:`sasaki.scenario.PAPER`), whatever its
    nominals: the scenario the paper's claims are about."""
    from .scenario import PAPER

    return scenario.with_(nominals=PAPER.nominals) == PAPER


def claims_heading(tested_on: str) -> str:
    """The heading of the paper's claims checked on a scenario (``summary.md``, the CLI)."""
    if tested_on == CLAIMS_ON_PAPER:
        return "The paper's claims"
    return "The paper's claims, tested on this scenario (not the paper's)"


def paper_claims(summary: dict) -> list[tuple[str, bool, str]]:
    """The paper's statements about its figure, checked on ``summary``.

    Returns ``(claim, holds, numbers)`` triples; needs both nominals.
    """
    q, c = summary["natural_quintic_tension"], summary["cubic"]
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


def _markdown(scenario: Scenario, summary: dict, claims: list) -> str:
    noms = [n for n in scenario.nominals]
    norms = ("All norms are J-norms, |v|_J = sqrt(v^T J v); L2 values are "
             "(int_0^T |.|_J^2 dt)^(1/2).")
    if scenario.group == "SE3":
        norms = ("On SE(3): all norms are I-norms, |v|_I = sqrt(v^T I v) with the metric I "
                 "(a part's with its block of I: eR, eOmega, etau with I[:3, :3], ep, eV, "
                 "eforce with I[3:, 3:]); L2 values are (int_0^T |.|_I^2 dt)^(1/2).")
    lines = [
        f"# Tracking experiment `{scenario.name}`",
        "",
        scenario.description,
        "",
        norms,
        "",
        "| quantity | " + " | ".join(noms) + " |",
        "|---|" + "---|" * len(noms),
    ]
    for k in summary_keys(scenario):
        lines.append(f"| `{k}` | " + " | ".join(f"{summary[n][k]:.6g}" for n in noms) + " |")
    if claims:
        heading = claims_heading(summary["paper_claims_tested_on"])
        lines += ["", f"## {heading}", "", "| claim | holds | numbers |", "|---|---|---|"]
        for text, ok, nums in claims:
            lines.append(f"| {text} | {'yes' if ok else 'NO'} | {nums} |")
    return "\n".join(lines) + "\n"


#: the columns of ``tracking_<nominal>.csv`` after ``t``, the J-norms and the error
#: and input vectors: the plant's state (attitude row-major, body velocity, torque)
PLANT_COLUMNS = (*(f"R{i}{j}" for i in range(3) for j in range(3)),
                 *(f"{f}_{ax}" for f in ("Omega", "tau") for ax in "xyz"))


def _csv(res: TrackingResult) -> str:
    """``tracking_<nominal>.csv``: one row per output sample.

    Columns: ``t`` (s); the J-norms ``eR_J, eOmega_J, etau_J, u_J, M_J`` and the
    cumulative ``u_L2_J, M_L2_J``; the vectors ``eR, eOmega, etau, tau_d, M, u``
    as ``<name>_x, _y, _z`` (body frame); then the plant's state
    (:data:`PLANT_COLUMNS`): its attitude ``R00 .. R22`` (row-major), its body
    velocity ``Omega_x .. Omega_z`` (rad/s) and its actuator torque ``tau_x ..
    tau_z`` (N m).
    """
    if res.scenario.group == "SE3":
        return _csv_se3(res)
    cols = {"t": res.t}
    for k in ("eR", "eOmega", "etau", "u", "M", "u_L2", "M_L2"):
        cols[f"{k}_J"] = res.norms[k]
    for k in ("eR", "eOmega", "etau", "tau_d", "M", "u"):
        for i, ax in enumerate("xyz"):
            cols[f"{k}_{ax}"] = res.outputs[k][:, i]
    plant = np.column_stack([res.field("R").reshape(-1, 9), res.field("Omega"),
                             res.field("tau")])
    cols.update(zip(PLANT_COLUMNS, plant.T))
    return _csv_text(cols)


#: the names of a twist's or a wrench's six entries in ``tracking_<nominal>.csv`` on SE(3)
SE3_AXES = ("wx", "wy", "wz", "vx", "vy", "vz")


def _csv_se3(res: TrackingResult) -> str:
    """``tracking_<nominal>.csv`` of an SE(3) run: ``t`` (s); the I-norms of the
    errors' parts ``eR, ep, eOmega, eV, etau, eforce`` and of ``u, M``, the cumulative
    ``u_L2, M_L2`` (each ``<name>_I``); the six-entry ``eg, exi, ew, w_d, M, u`` as
    ``<name>_wx .. _wz`` (rotation) and ``_vx .. _vz`` (translation), body frame; the
    plant's pose ``g00 .. g33`` (row-major), twist ``xi_*`` and wrench ``w_*``."""
    cols = {"t": res.t}
    for k in ("eR", "ep", "eOmega", "eV", "etau", "eforce", "u", "M", "u_L2", "M_L2"):
        cols[f"{k}_I"] = res.norms[k]
    for k in ("eg", "exi", "ew", "w_d", "M", "u"):
        cols.update((f"{k}_{ax}", res.outputs[k][:, i]) for i, ax in enumerate(SE3_AXES))
    g = res.field("g").reshape(-1, 16)
    cols.update((f"g{i}{j}", g[:, 4 * i + j]) for i in range(4) for j in range(4))
    for k in ("xi", "w"):
        cols.update((f"{k}_{ax}", v) for ax, v in zip(SE3_AXES, res.field(k).T))
    return _csv_text(cols)


def _csv_text(cols: dict) -> str:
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
) -> dict:
    """Run ``scenario`` (both boundary problems, both simulations) and write ``out``.

    ``out=None`` computes without writing anything (the benchmark's timing);
    otherwise ``out`` is checked and created first (:func:`prepare_out_dir`).
    ``backend`` (``"auto" | "c" | "numpy"``) is resolved once
    (:func:`sasaki.backends.resolve_backend`) and used by every solve and
    simulation.  Returns the summary dict that ``summary.json`` holds.
    """
    from .backends import resolve_backend

    if out is not None:
        out = prepare_out_dir(out)
    backend = resolve_backend(backend)
    for nominal in scenario.nominals:  # a run over the limits is refused before any solve
        check_run(scenario, nominal)
    t0 = time.perf_counter()
    _load_systems(scenario, backend)
    results: dict[str, TrackingResult] = {}
    solutions = {}
    for nominal in scenario.nominals:
        log.info("solving the %s boundary problem (%s backend)", nominal, backend)
        sol = plan(scenario, nominal, backend)
        solutions[nominal] = sol
        log.info("  %d Newton iterations, residual %.2e", sol.iterations,
                 sol.residual_history[-1])
        log.info("simulating tracking of the %s nominal", nominal)
        results[nominal] = track(scenario, nominal, sol, backend)
    summary = _summary(scenario, results, solutions)
    summary["compute_seconds"] = time.perf_counter() - t0
    if out is not None:
        _write(out, scenario, summary, results, solutions, plots)
    return summary


def _load_systems(scenario: Scenario, backend: str) -> None:
    """Load every system ``scenario`` needs before any solve.

    A first run compiles the generated C for tens of seconds; each compile is
    announced by :func:`sasaki.backends.build.build_shared` (``sasaki``
    logger, INFO: the library and its place in the cache).  The loaded
    libraries stay cached in the process, so the solves and simulations after
    this start at once.
    """
    if backend != "c":
        return
    from .bvp.problems import get_problem
    from .dynamics import load_system
    from .layouts import GROUP_NOMINAL_OF
    from .tracking import tracking_system

    names = []
    for nominal in scenario.nominals:
        problem, tracking = NOMINALS[nominal][0], tracking_system(scenario, nominal)
        if scenario.group == "SE3":  # the closed loop's nominal is the BVP's system
            names += [GROUP_NOMINAL_OF[tracking], tracking]
            continue
        if scenario.waypoints is not None:
            problem = SPLINES[nominal]  # the same system as the two-point problem's
        names += [get_problem(problem).system, tracking]
    for name in dict.fromkeys(names):
        load_system(name, "c")


def _summary(scenario: Scenario, results: dict, solutions: dict) -> dict:
    """The dict of ``summary.json`` (without ``compute_seconds``)."""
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
    if scenario.waypoints is not None:
        for n, s in solutions.items():
            summary["nominal_solutions"][n].update(
                problem=s.problem, knots=s.knots.tolist(),
                max_top_jet_jump=float(np.abs(s.jumps[:, -1]).max(initial=0.0)))
    summary["saturation_switches"] = {n: list(map(float, r.switches)) for n, r in results.items()}
    summary["scenario"] = scenario.to_dict()
    summary["versions"] = versions()
    # the paper's claims are about its SO(3) figure's keys
    both = ({"natural_quintic_tension", "cubic"} <= set(scenario.nominals)
            and scenario.group == "SO3")
    claims = paper_claims(summary) if both else []
    summary["paper_claims"] = [{"claim": c, "holds": ok, "numbers": s} for c, ok, s in claims]
    summary["paper_claims_tested_on"] = CLAIMS_ON_PAPER if is_paper(scenario) else CLAIMS_ON_OTHER
    return summary


def _write(out: Path, scenario: Scenario, summary: dict, results: dict, solutions: dict,
           plots: bool) -> None:
    """Write every result file into ``out``, then the manifest (see the module doc)."""
    log.info("writing %s", out)
    previous = _read_manifest(out)
    # an interrupted rerun must not look like a complete run
    for name in (MANIFEST, "summary.json"):
        (out / name).unlink(missing_ok=True)
    written: list[Path] = []
    arrays = {}
    for n, r in results.items():
        arrays[f"{n}/t"] = r.t
        arrays[f"{n}/states"] = r.states
        for k, v in r.outputs.items():
            arrays[f"{n}/{k}"] = v
        norm = "_I" if scenario.group == "SE3" else "_J"  # the metric's name
        for k, v in r.norms.items():
            arrays[f"{n}/{k}{norm}"] = v
        written.append(write_text(out / f"tracking_{n}.csv", _csv(r)))
        written.append(solutions[n].save(out / f"nominal_{n}.npz"))
    written.append(write_via(out / "tracking.npz", lambda tmp: np.savez_compressed(tmp, **arrays)))
    if plots:
        from . import plot

        log.info("plotting")
        written += plot.figures(results, out)
    claims = [(c["claim"], c["holds"], c["numbers"]) for c in summary["paper_claims"]]
    written.append(write_text(out / "summary.md", _markdown(scenario, summary, claims)))
    # summary.json after the other results, the manifest last: its presence
    # means the run completed
    text = json.dumps(summary, indent=2, sort_keys=False) + "\n"
    written.append(write_text(out / "summary.json", text))
    files = {p.name: _sha256(p) for p in written}
    _remove_stale(out, previous, files)
    manifest = {"format": _MANIFEST_FORMAT, "sasaki": versions()["sasaki"], "files": files}
    write_text(out / MANIFEST, json.dumps(manifest, indent=2) + "\n")


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _read_manifest(out: Path) -> dict[str, str]:
    """``{name: sha256}`` of the manifest in ``out`` (``{}`` if none or unreadable)."""
    try:
        doc = json.loads((out / MANIFEST).read_text(encoding="utf-8"))
        files = doc["files"]
    except (OSError, ValueError, KeyError, TypeError):
        return {}
    if not isinstance(files, dict):
        return {}
    return {k: v for k, v in files.items() if isinstance(k, str) and isinstance(v, str)}


def _remove_stale(out: Path, previous: dict[str, str], current: dict[str, str]) -> None:
    """Remove the files of ``previous`` that this run did not rewrite.

    Only plain names inside ``out`` whose content still has the recorded
    sha256 are removed: a file edited since, or a name that points elsewhere,
    is left alone.
    """
    for name, digest in previous.items():
        if name in current or name != Path(name).name or name in ("", ".", ".."):
            continue
        path = out / name
        if path.is_file() and not path.is_symlink() and _sha256(path) == digest:
            log.info("removing %s of the previous run", path)
            path.unlink()
