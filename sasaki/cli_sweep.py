"""``sasaki sweep`` and ``sasaki sweep plot``: their parsers and what they run.

A sweep runs many scenarios into a resumable Parquet store
(:mod:`sasaki.sweep`); ``sweep plot`` draws one.  Both end on the exit-code
map of :mod:`sasaki.cli_common`.
"""
from __future__ import annotations

import argparse
import importlib.util
import logging
import sys
from typing import Any

from .cli_common import (
    FAILED,
    USAGE_ERROR,
    _backend,
    _backend_option,
    _Elapsed,
    _fail,
    _refuse,
    _Refused,
)
from .sweep.plot import BINS, KINDS, MAX_BINS
from .sweep.studies import BUILTIN as BUILTIN_STUDIES


def _add_sweep_command(sub) -> None:
    """``sweep``: many scenarios on a process pool or Dask, into a Parquet store."""
    p = sub.add_parser(
        "sweep",
        help="run a parameter sweep (a TOML spec) into a resumable Parquet store",
        description=(
            "Run every point of a sweep spec (a base scenario with grid axes or random "
            "samples; see sasaki.sweep.spec) into --out: one Parquet part per finished batch "
            "and a manifest.  A rerun into the same directory computes only the missing "
            "points (damaged parts are set aside and recomputed); another spec there is "
            "refused unless --force, and a second run into a directory being written is "
            "refused.  Progress: a bar on a "
            "terminal, else a log line a minute.  Results: sasaki.sweep.load(DIR).  Needs "
            "the [sweep] extra."
        ),
    )
    p.add_argument("spec", nargs="?", help="sweep spec (TOML)")
    p.add_argument("--builtin", choices=tuple(BUILTIN_STUDIES),
                   help="a built-in study instead of a spec (sasaki.sweep.studies)")
    p.add_argument("--out", help="result directory (created or resumed; required)")
    p.add_argument("--verify", metavar="DIR",
                   help="check the store DIR without computing: a line per problem and a "
                        "summary; exit 0 intact, 1 damaged, 2 not a store")
    p.add_argument("--workers", type=int, default=None,
                   help="local worker processes (default: the cores; 0: serially here; at "
                        "most the cores unless --oversubscribe); with --dask-local the "
                        "cluster's workers")
    p.add_argument("--oversubscribe", action="store_true",
                   help="start --workers processes even when they are more than the cores")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                       help="run on this Dask scheduler's workers")
    where.add_argument("--dask-local", action="store_true",
                       help="run on a local Dask cluster (distributed.LocalCluster)")
    p.add_argument("--wait-workers", type=float, default=60.0, metavar="SECONDS",
                   help="with Dask: how long to wait for a worker, at the start or after "
                        "every worker left, before failing (default 60)")
    p.add_argument("--force", action="store_true",
                   help="replace the results of another sweep in --out")
    _backend_option(p)
    p.add_argument("--quiet", action="store_true", help="no progress")
    p.set_defaults(func=_cmd_sweep)


def _cmd_sweep(args: argparse.Namespace) -> int:
    missing = [m for m in ("pandas", "pyarrow", "tqdm") if importlib.util.find_spec(m) is None]
    if (args.scheduler or args.dask_local) and importlib.util.find_spec("distributed") is None:
        missing.append("dask[distributed]")
    if missing:
        print(f"sasaki sweep: needs {', '.join(missing)}; install the extra with: "
              "pip install 'sasaki[sweep]'", file=sys.stderr)
        return USAGE_ERROR
    from . import sweep
    from .sweep.run import ClusterError, check_options

    _sweep_logging(args.quiet)
    if args.verify is not None:
        return _verify_store(args)
    if (args.spec is None) == (args.builtin is None):
        print("sasaki sweep: give a spec file or --builtin NAME (one of them)", file=sys.stderr)
        return USAGE_ERROR
    if args.out is None:
        print("sasaki sweep: give the result directory: --out DIR", file=sys.stderr)
        return USAGE_ERROR
    from .experiment import OutputPathError

    try:
        check_options(args.workers, args.scheduler, args.wait_workers, flags=True)
    except ValueError as e:
        return _refuse("sweep", e)
    try:
        if args.builtin:
            from .sweep.studies import BUILTIN

            spec = sweep.loads_spec(BUILTIN[args.builtin], f"built-in {args.builtin}")
        else:
            spec = sweep.load_spec(args.spec)
        backend = _backend(args)
        stats = sweep.run(spec, args.out, workers=args.workers, scheduler=args.scheduler,
                          dask_local=args.dask_local, force=args.force, backend=backend,
                          progress=False if args.quiet else None,
                          oversubscribe=args.oversubscribe, wait_workers=args.wait_workers)
    except (_Refused, sweep.StoreError, sweep.SpecError, OutputPathError) as e:
        return _refuse("sweep", e)
    except (ClusterError, OSError) as e:
        return _fail("sweep", e)
    if not args.quiet:
        print(f"{stats['computed']} of {stats['points']} points computed "
              f"({stats['failed']} failed) in {stats['seconds']:.1f} s on "
              f"{stats['workers']} workers; results in {args.out}")
    if stats["computed"] and stats["failed"] == stats["computed"]:
        print(f"sasaki sweep: every point failed ({stats['failed']} of {stats['computed']}); "
              f"their errors are in the error column of sasaki.sweep.load({args.out!r})",
              file=sys.stderr)
        return FAILED
    return 0


def _verify_store(args: argparse.Namespace) -> int:
    """``sweep --verify DIR``: 0 intact, 1 damaged, 2 not a store (or other arguments)."""
    from .sweep.store import StoreError, verify

    if args.spec is not None or args.builtin is not None or args.out is not None:
        print("sasaki sweep: --verify DIR takes no spec, --builtin or --out", file=sys.stderr)
        return USAGE_ERROR
    try:
        verdict = verify(args.verify)
    except StoreError as e:
        return _refuse("sweep", e)
    except OSError as e:
        return _fail("sweep", e)
    for line in verdict.lines:
        print(line)
    print(verdict.summary)
    return FAILED if verdict.damaged else 0


def _sweep_logging(quiet: bool) -> None:
    """The sweep's lines on stderr, on a terminal or not: its warnings, and its progress
    unless ``quiet``; not the solver's INFO lines (``sasaki.bvp``), which a serial
    run (``--workers 0``) would print from this process."""
    logger = logging.getLogger("sasaki")
    if not logger.handlers:
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(_Elapsed())
        logger.addHandler(handler)
    logger.setLevel(logging.WARNING)
    # quiet: the sweep's logger inherits WARNING (not a level of its own that outlives the call)
    logging.getLogger("sasaki.sweep").setLevel(logging.NOTSET if quiet else logging.INFO)


#: the command ``sasaki sweep plot`` (one argv word for the parser, see :func:`main`)
_SWEEP_PLOT = "sweep plot"


def _add_sweep_plot_command(sub: Any) -> None:
    """``sweep plot DIR``: its own parser, since ``sweep SPEC`` takes a positional."""
    p = sub.add_parser(
        _SWEEP_PLOT,
        help="draw a sweep: `sasaki sweep plot DIR`",
        description=(
            "Draw the sweep in DIR into DIR/sweep_<metric>.{png,pdf}: for two grid axes a "
            "heat map of (a - b) / b of the metric between two nominals with its zero contour, "
            "for one axis the metric's curves, for random samples the same heat map over "
            "--bins x --bins equal-width bins of the two axes (a bin the median of its "
            "points; --kind scatter: every point, coloured by the nominal with the smaller "
            "metric).  The default axes are the "
            "spec's first two.  Where other axes vary, a cell (or a curve's point) is the "
            "median over its points, and the figure says over how many; --where fixes them."
        ),
    )
    p.add_argument("dir", help="a sweep's result directory")
    p.add_argument("--metric", default=None,
                   help="per-nominal column: u_L2_J, M_L2_J, max_etau_J, final_eR_J, ... (on "
                        "SE(3) u_L2_I, M_L2_I, ...; with the bound ff_cost); default u_L2_J, "
                        "on SE(3) u_L2_I")
    p.add_argument("--nominals", nargs=2, metavar=("A", "B"), help="the two compared")
    p.add_argument("--axes", nargs="+", metavar="AXIS", help="one or two axes drawn")
    p.add_argument("--where", action="append", metavar="AXIS=VALUE",
                   help="draw only the points with this value of an axis not drawn "
                        "(repeatable), e.g. --where maneuver.T=2")
    p.add_argument("--kind", choices=KINDS, default=None,
                   help="over two axes: heat (default; for random samples binned) or scatter")
    p.add_argument("--bins", default=None, metavar="N",
                   help=f"bins per axis of a random design's heat map, 1 to {MAX_BINS} "
                        f"(default {BINS})")
    p.add_argument("--out", help="file stem (default DIR/sweep_<metric>)")
    p.set_defaults(func=_cmd_sweep_plot)


def _cmd_sweep_plot(args: argparse.Namespace) -> int:
    if importlib.util.find_spec("pyarrow") is None or importlib.util.find_spec("pandas") is None:
        print("sasaki sweep plot: needs pandas and pyarrow; install the extra with: "
              "pip install 'sasaki[sweep]'", file=sys.stderr)
        return USAGE_ERROR
    from .sweep import StoreError
    from .sweep.plot import parse_where, plot

    try:
        paths = plot(args.dir, args.metric, args.nominals, args.axes, args.out,
                     where=parse_where(args.where), kind=args.kind, bins=args.bins)
    except (StoreError, ValueError) as e:  # not a sweep, or an axis/value it does not have
        return _refuse("sweep plot", e)
    except OSError as e:
        return _fail("sweep plot", e)
    for p in paths:
        print(p)
    return 0
