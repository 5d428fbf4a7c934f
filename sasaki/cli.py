"""Command line interface: ``sasaki <command>`` (also ``python -m sasaki.cli``).

Commands: ``paper`` (the paper's experiment end to end), ``simulate`` (any
scenario file), ``plan`` (solve and save one nominal trajectory),
``scenario show`` (print a built-in scenario as TOML), ``sweep`` (a
parameter sweep into a Parquet store), ``check`` (the paper
check verdicts) and ``derive`` (regenerate ``generated/``).  Exit status, one
map for every command (:func:`exit_code`): 0 success, 1 the computation ran
and failed (no convergence, a time limit spent, an overflow, a compile
error), 2 bad usage or input (arguments, a bad scenario or value, an output
location that cannot be written, a backend that cannot run, a missing
optional dependency, an input over the memory limit), 130 interrupted
(Ctrl-C), 143 terminated (SIGTERM).  An error is one line on stderr.
Progress goes to the ``sasaki`` logger, shown on stderr when it is a terminal.
"""
from __future__ import annotations

import argparse
import importlib.util
import logging
import signal
import subprocess
import sys
import threading
from pathlib import Path
from typing import NoReturn

from .cli_common import (
    _REPORTED,
    EXIT_CODES,
    FAILED,
    INTERRUPTED,
    OK,
    TERMINATED,
    USAGE_ERROR,
    _backend,
    _backend_option,
    _deprecations,
    _Elapsed,
    _fail,
    _Interrupted,
    _refuse,
    _Refused,
    _report,
    exit_code,
)
from .cli_sweep import _SWEEP_PLOT, _add_sweep_command, _add_sweep_plot_command

__all__ = ["main", "build_parser", "exit_code", "EXIT_CODES", "OK", "FAILED", "USAGE_ERROR",
           "INTERRUPTED", "TERMINATED"]


def _configure_logging(quiet: bool) -> None:
    """Show the ``sasaki`` logger's INFO lines on stderr if it is a terminal, unless ``quiet``."""
    logger = logging.getLogger("sasaki")
    if quiet or not sys.stderr.isatty() or logger.handlers:
        return
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(_Elapsed())
    logger.addHandler(handler)
    logger.setLevel(logging.INFO)


def _run_scenario(args: argparse.Namespace, scenario) -> int:
    from .experiment import prepare_out_dir, run

    backend = _backend(args)
    out = prepare_out_dir(args.out)
    summary = run(scenario, out, plots=not args.no_plots, backend=backend)
    if not args.quiet:
        from .tracking import summary_keys

        noms = list(scenario.nominals)
        print(f"{'':16s}" + "".join(f"{n:>25s}" for n in noms))
        for k in summary_keys(scenario):
            print(f"{k:16s}" + "".join(f"{summary[n][k]:25.6g}" for n in noms))
        if summary["paper_claims"]:
            from .experiment import claims_heading

            print(f"{claims_heading(summary['paper_claims_tested_on'])}:")
        for c in summary["paper_claims"]:
            print(f"  {'holds' if c['holds'] else 'FAILS'}: {c['claim']} ({c['numbers']})")
        print(f"wrote {out}/summary.json ({summary['compute_seconds']:.2f} s compute)")
    return 0


def _cmd_optimum(args: argparse.Namespace) -> int:
    """The minimum-command studies of :mod:`sasaki.optimum` for a scenario."""
    from .errors import ScenarioError
    from .experiment import OutputPathError, prepare_out_dir
    from .optimum import run
    from .scenario import load

    try:
        scenario = load(args.scenario)
        if scenario.group != "SO3":  # the minimum command on SE(3) is not in its studies yet
            raise ScenarioError(f"scenario {scenario.name!r} is on {scenario.group}: the "
                                "optimum studies run on SO(3) scenarios only")
        out = prepare_out_dir(args.out)
        res = run(scenario, out, backend=_backend(args), plots=not args.no_plots)
    except (ImportError, OutputPathError, ScenarioError) as e:
        return _refuse("optimum", e)
    except _REPORTED as e:
        return _report("optimum", e)
    if not args.quiet:
        for k, v in res["nominal_costs"].items():
            print(f"1/2 int |M|_J^2  {k:38s} {v:.8g}")
        for k, v in res["open_loop_from_offset"].items():
            # the costs from the offset start, and the bounds on |M|_2 (N m) beside them
            name = "max |M|_2" if k in ("max_M", "M_max") else "1/2 int |M|_J^2"
            print(f"{name:16s} {'from the offset, ' + k:38s} {v:.8g}")
        for r in res["tension_study"]:
            print(f"C = {r['C']:<5g} best eps1 = {r['eps1']:.4g}, eps2 = {r['eps2']:.4g}: "
                  f"{r['ratio']:.4f} x optimum (paper tensions {r['ratio_paper']:.4f} x)")
        print(f"wrote {out}/optimum.json")
    return 0


def _cmd_paper(args: argparse.Namespace) -> int:
    from .experiment import OutputPathError
    from .scenario import PAPER

    scenario = PAPER
    if args.with_optimum:
        scenario = PAPER.with_(nominals=(*PAPER.nominals, "min_command"))
    try:
        return _run_scenario(args, scenario)
    except OutputPathError as e:
        return _refuse("paper", e)
    except _REPORTED as e:
        return _report("paper", e)


def _cmd_simulate(args: argparse.Namespace) -> int:
    from .experiment import OutputPathError
    from .scenario import load

    try:
        scenario = load(args.scenario)
        return _run_scenario(args, scenario)
    except OutputPathError as e:
        return _refuse("simulate", e)
    except _REPORTED as e:
        return _report("simulate", e)


def _cmd_plan(args: argparse.Namespace) -> int:
    from .experiment import OutputPathError, check_out_file, plan
    from .scenario import NOMINALS, load, nominal_name

    args.nominal = nominal_name(args.nominal, "--nominal")
    if args.waypoints is not None:
        return _plan_waypoints(args)
    out = args.out if args.out is not None else f"nominal_{args.nominal}.npz"
    try:
        scenario = load(args.scenario or "paper")
        backend = _backend(args)
        check_out_file(out)
        if not out.endswith(".npz"):  # the name BVPSolution.save writes
            out = str(check_out_file(out + ".npz"))
        sol = plan(scenario, args.nominal, backend)
        out = sol.save(out)
    except OutputPathError as e:
        return _refuse("plan", e)
    except _REPORTED as e:
        return _report("plan", e)
    if not args.quiet:
        print(
            f"{NOMINALS[args.nominal][0]}: {sol.iterations} iterations, residual "
            f"{sol.residual_history[-1]:.3g}, cost {sol.cost:.10g}; wrote {out}"
        )
    return 0


def _plan_waypoints(args: argparse.Namespace) -> int:
    """``sasaki plan --waypoints FILE``: the spline of one nominal through the
    scenario's waypoints, saved with its samples and figure into ``--out``."""
    from .errors import ScenarioError
    from .experiment import OutputPathError, plan, prepare_out_dir, write_spline
    from .scenario import load

    try:
        scenario = load(args.waypoints)
        if scenario.waypoints is None:
            raise ScenarioError(f"{args.waypoints}: no [[maneuver.waypoints]] (a two-point "
                                "scenario: use --scenario)")
        scenario.spline_data(args.nominal)  # a nominal without a spline: before any work
        backend = _backend(args)
        out = prepare_out_dir(args.out if args.out is not None else "results/spline")
        sol = plan(scenario, args.nominal, backend)
        stem = f"spline_{args.nominal}"
        written = write_spline(sol, out, stem, scenario.samples, plots=not args.no_plots)
    except OutputPathError as e:
        return _refuse("plan", e)
    except _REPORTED as e:
        return _report("plan", e)
    if not args.quiet:
        print(f"{sol.problem} spline through {len(sol.knots)} waypoints: {sol.iterations} "
              f"iterations, residual {sol.residual:.3g}, cost {sol.cost:.10g}; wrote "
              + ", ".join(str(p) for p in written))
    return 0


def _cmd_build(args: argparse.Namespace) -> int:
    """Compile every generated C system into the build cache (one-time cost)."""
    import time

    from .backends import build, load_c_library
    from .backends.c_backend import StaleLibraryError
    from .errors import CompilationError
    from .layouts import SYSTEM_NAMES

    if not build.have_compiler():  # nothing to build with: a backend that cannot run
        return _refuse("build", _Refused(
            f"no working C compiler ({' '.join(build.compiler())!r} does not run); install "
            "one or set CC (the other commands run with --backend numpy without one)"))
    for name in SYSTEM_NAMES:
        t0 = time.perf_counter()
        try:
            load_c_library(name)
        except (CompilationError, StaleLibraryError) as e:
            return _fail("build", e)
        if not args.quiet:
            print(f"{name}: ready ({time.perf_counter() - t0:.1f} s)")
    return 0


def _cmd_scenario(args: argparse.Namespace) -> int:
    from .errors import ScenarioError
    from .scenario import load, to_toml

    try:
        sys.stdout.write(to_toml(load(args.name)))
    except ScenarioError as e:
        return _fail("scenario show", e)
    return 0


def _cmd_check(args: argparse.Namespace) -> int:
    """Print the paper check report, generated/paper_check.md."""
    import sasaki.generated

    report = Path(sasaki.generated.__file__).resolve().parent / "paper_check.md"
    if not report.is_file():
        print(
            f"sasaki check: {report} does not exist yet; run `make derive` "
            "(or `sasaki derive`) to produce it",
            file=sys.stderr,
        )
        return FAILED
    sys.stdout.write(report.read_text(encoding="utf-8"))
    return 0


def _cmd_derive(args: argparse.Namespace) -> int:
    """Run ``python -m sasaki.derive`` (needs the ``derive`` extra)."""
    missing = [m for m in ("sympy", "jinja2") if importlib.util.find_spec(m) is None]
    if missing:
        print(
            f"sasaki derive: needs {' and '.join(missing)}; "
            "install them with: pip install 'sasaki[derive]'",
            file=sys.stderr,
        )
        return USAGE_ERROR
    cmd = [sys.executable, "-m", "sasaki.derive", *args.derive_args]
    rc = subprocess.call(cmd)
    if rc < 0:  # the derivation ended by a signal: the map's code for it
        return {int(signal.SIGINT): INTERRUPTED, int(signal.SIGTERM): TERMINATED}.get(-rc, FAILED)
    return rc if rc in (OK, FAILED, USAGE_ERROR) else FAILED


class _Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line on stderr (exit :data:`USAGE_ERROR`)."""

    def error(self, message: str) -> NoReturn:
        self.exit(USAGE_ERROR, f"{self.prog}: {message} (see `{self.prog} --help`)\n")


def _epilog() -> str:
    """The exit codes, one line each, for ``sasaki --help``."""
    import textwrap

    return "exit status (every command):\n" + "\n".join(
        textwrap.fill(meaning, 78, initial_indent=f"  {code:<5d}", subsequent_indent=" " * 7)
        for code, meaning in EXIT_CODES.items())


def build_parser() -> argparse.ArgumentParser:
    """The parser of ``sasaki`` and its commands (``sweep plot`` one of them, see :func:`main`)."""
    from . import __version__

    parser = _Parser(
        prog="sasaki",
        description="Derive, check and run the dynamics of the generalized Sasaki metric on SO(3).",
        epilog=_epilog(),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"sasaki {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="command", parser_class=_Parser)
    _add_derivation_commands(sub)
    _add_experiment_commands(sub)
    _add_sweep_command(sub)
    _add_sweep_plot_command(sub)
    _add_tool_commands(sub)
    return parser


def _add_derivation_commands(sub) -> None:
    """``derive`` and ``check``: the symbolic side."""
    p = sub.add_parser(
        "derive",
        help="regenerate generated/ from the symbolic derivation",
        description="Run python -m sasaki.derive; further arguments (e.g. --check) are passed on.",
    )
    p.set_defaults(func=_cmd_derive)

    p = sub.add_parser(
        "check",
        help="print the paper check report (generated/paper_check.md)",
        description=(
            "Print generated/paper_check.md: the verdict of every check of the paper's "
            "equations against the symbolic derivation (written by `sasaki derive`)."
        ),
    )
    p.set_defaults(func=_cmd_check)


def _run_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", default="results/paper", help="output directory (created)")
    p.add_argument("--no-plots", action="store_true", help="skip the figures")
    _backend_option(p)
    p.add_argument("--quiet", action="store_true",
                   help="no progress and no table (progress is shown only on a terminal)")


def _add_experiment_commands(sub) -> None:
    """``paper``, ``simulate``, ``optimum`` and ``plan``: solve and simulate."""
    p = sub.add_parser(
        "paper",
        help="run the paper's experiment end to end",
        description=(
            "Solve both nominal trajectories of the paper's scenario (natural quintic in "
            "tension, Riemannian cubic), simulate tracking each with first-order actuator "
            "dynamics, and write summary.json, summary.md, per-sample .npz/.csv, the nominal "
            "solutions and the figures tracking_errors.{png,pdf}, weighted_L2.{png,pdf} "
            "into --out.  The scenario is `sasaki scenario show paper`."
        ),
    )
    _run_options(p)
    p.add_argument("--with-optimum", action="store_true",
                   help="also track the minimum-command trajectory (the true optimum of "
                        "1/2 int |M|_J^2 for the paper's actuator, torques free at the ends)")
    p.set_defaults(func=_cmd_paper)

    p = sub.add_parser(
        "simulate",
        help="run a tracking scenario from a TOML file",
        description=(
            "Like `sasaki paper`, for any scenario: a TOML file with the fields of "
            "`sasaki scenario show paper` (unknown keys are errors), or a built-in name."
        ),
    )
    p.add_argument("--scenario", required=True,
                   help="TOML file, or a built-in name (paper, waypoints, se3-docking, se3-auv)")
    _run_options(p)
    p.set_defaults(func=_cmd_simulate)

    p = sub.add_parser(
        "optimum",
        help="how far the nominals are from the minimum-command optimum",
        description=(
            "For a scenario: the feed-forward cost 1/2 int |M|_J^2 of the natural quintic "
            "and the cubic against the minimum-command optimum, the best open-loop command "
            "from the plant's offset start (unsaturated and saturated), and the tensions "
            "that bring the quintic closest to the optimum for several actuator time "
            "constants C.  Writes optimum.json and tension_ratio.{png,pdf} into --out."
        ),
    )
    p.add_argument("--scenario", default="paper", help="TOML file or built-in name (paper)")
    p.add_argument("--out", default="results/optimum", help="output directory (created)")
    p.add_argument("--no-plots", action="store_true", help="skip the figure")
    _backend_option(p)
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=_cmd_optimum)
    _add_plan_command(sub)


def _add_plan_command(sub) -> None:
    """``plan``: solve and save one nominal (or a spline through waypoints)."""
    from .scenario_schema import NOMINALS, RENAMED_NOMINALS

    p = sub.add_parser(
        "plan",
        help="solve and save one nominal trajectory (or a spline through waypoints)",
        description=(
            "Solve the boundary-value problem of one nominal of a scenario and save the "
            "solution (.npz with metadata; sasaki.bvp.load_solution reads it).  With "
            "--waypoints FILE (a scenario with [[maneuver.waypoints]]): solve the nominal's "
            "spline through them and write spline_<nominal>.npz (sasaki.spline.load_spline "
            "reads it), spline_<nominal>.csv (t, R row-major, the jets on output.samples "
            "uniform times) and spline_<nominal>.{png,pdf} into the directory --out."
        ),
    )
    which = p.add_mutually_exclusive_group()
    # default None, not "paper": argparse sees a conflict only for a non-default value
    which.add_argument("--scenario", help="TOML file or built-in name (default paper)")
    which.add_argument("--waypoints", metavar="FILE.toml",
                       help="a scenario with [[maneuver.waypoints]]: plan its spline")
    # the old name quintic_tension is accepted for one release (a deprecation line)
    p.add_argument("--nominal", choices=(*NOMINALS, *RENAMED_NOMINALS),
                   metavar="{" + ",".join(NOMINALS) + "}", default="natural_quintic_tension",
                   help="which nominal (natural_quintic_tension = the natural quintic in "
                        "tension, the paper's; min_command = the minimum-command optimum, "
                        "two-point only)")
    p.add_argument("--out", help="output .npz (default nominal_<nominal>.npz); with "
                                 "--waypoints an output directory (default results/spline)")
    p.add_argument("--no-plots", action="store_true", help="with --waypoints: skip the figure")
    _backend_option(p)
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=_cmd_plan)


def _add_tool_commands(sub) -> None:
    """``build`` and ``scenario``: the build cache and scenario files."""
    p = sub.add_parser(
        "build",
        help="compile the generated C systems into the cache",
        description=(
            "Compile every generated C system once into the build cache "
            "(~/.cache/sasaki, or $SASAKI_CACHE_DIR), so that later runs start at once.  "
            "Without a working C compiler ($CC, default cc) it exits 2 (a backend that "
            "cannot run) and compiles nothing; a compile that fails exits 1."
        ),
    )
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=_cmd_build)

    p = sub.add_parser("scenario", help="scenario files: `scenario show NAME`")
    ssub = p.add_subparsers(dest="scenario_command", metavar="action", required=True)
    q = ssub.add_parser(
        "show",
        help="print a scenario as TOML",
        description="Print a built-in scenario (or validate and re-print a file) as TOML.",
    )
    q.add_argument("name", help="built-in name (paper) or a TOML file")
    q.set_defaults(func=_cmd_scenario)


def _raise_interrupted(signum, frame):
    raise _Interrupted(signum)


def _catch_signals() -> dict:
    """Route SIGINT and SIGTERM to :class:`_Interrupted`; returns the handlers to restore.

    Only Python's default handlers are replaced (``default_int_handler``,
    ``SIG_DFL``), and only in the main thread (where signal handlers can be set).
    SIGTERM ends a command as Ctrl-C does: what a command writes is atomic, and
    a sweep stops its workers.
    """
    if threading.current_thread() is not threading.main_thread():
        return {}
    defaults = {signal.SIGINT: signal.default_int_handler, signal.SIGTERM: signal.SIG_DFL}
    return {sig: signal.signal(sig, _raise_interrupted) for sig, default in defaults.items()
            if signal.getsignal(sig) == default}


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:2] == ["sweep", "plot"]:  # `sweep SPEC` takes a positional: plot is its own parser
        argv = [_SWEEP_PLOT, *argv[2:]]
    elif argv[:1] == ["sweep-plot"]:  # the command's earlier name
        print("sasaki: the command is `sasaki sweep plot` (no hyphen)", file=sys.stderr)
        return USAGE_ERROR
    args, extra = parser.parse_known_args(argv)
    if args.command == "derive":
        args.derive_args = extra
    elif extra:
        print(f"sasaki {args.command}: unrecognized arguments: {' '.join(extra)} (see "
              f"`sasaki {args.command} --help`)", file=sys.stderr)
        return USAGE_ERROR
    if args.command is None:
        print("sasaki: give a command (see `sasaki --help`)", file=sys.stderr)
        return USAGE_ERROR
    _configure_logging(getattr(args, "quiet", False))
    previous = _catch_signals()
    try:
        with _deprecations(args.command):
            return int(args.func(args))
    except (KeyboardInterrupt, _Interrupted) as e:
        # every result file is written atomically, so nothing partial is left
        term = getattr(e, "signum", signal.SIGINT) == signal.SIGTERM
        print(f"sasaki {args.command}: {'terminated' if term else 'interrupted'}",
              file=sys.stderr)
        return TERMINATED if term else INTERRUPTED
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


if __name__ == "__main__":
    sys.exit(main())
