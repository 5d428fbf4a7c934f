"""Bit identity of the solvers' answers: a refactor's check against the commit before it.

For the paper's problems and the battery's, records every solution's node
times and node states (their bytes, float64, hashed with sha256) and its
stage records (``sol.stages`` as canonical JSON: sorted keys, exact floats,
without the wall time ``seconds``, the one field a rerun changes) into
``benchmarks/results/bit_identity-<commit>.json``.  A solve that fails is
recorded too: its error's class, its best residual and its stages.

The problems:

* the paper's (:data:`sasaki.scenario.PAPER`): what ``sasaki paper``
  solves (:func:`sasaki.experiment.plan` of every nominal, ``min_command``
  from the quintic's curve) and what ``sasaki optimum`` solves beside it
  (:func:`sasaki.optimum.nominal_costs`: ``min_command`` from the cubic,
  from the flat guess and from the flat guess on one segment;
  :func:`sasaki.optimum.open_loop_from_offset`: ``min_command_mixed`` from
  the plant's offset start);
* the splines of the shipped waypoint scenario (``scenarios/waypoints.toml``);
* the battery (``tests/battery.py``, seeds 2024, 7 and 90210, its four
  problem types): the first ``--limit`` indices per type and seed (default
  20), all 200 with ``--full``.

Usage::

    python benchmarks/bit_identity.py [--limit N | --full]      # this tree
    python benchmarks/bit_identity.py --commit REV [--limit N]  # REV, exported
    python benchmarks/bit_identity.py --against REV [--limit N] # both, compared
    python benchmarks/bit_identity.py --compare A.json B.json

``--commit`` exports ``REV`` with ``git archive`` into a temporary folder
(``derive/``, ``generated/`` and ``templates/`` linked into its package, as
``pyproject.toml``'s package-dir installs them; ``benchmarks/bench_sweep.py``
does the same) and records it in a subprocess that imports that package.
``--compare`` prints every difference and exits 1 if there is any (0 if
none).  Solves run without a time limit (``--time-limit`` sets one; the
``plan`` solves without it have :func:`sasaki.experiment.plan`'s default): a
budget makes the answer depend on the machine's speed.
"""
from __future__ import annotations

import argparse
import hashlib
import importlib.util
import json
import os
import subprocess
import sys
import tempfile
import traceback
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
RESULTS = REPO / "benchmarks" / "results"
SEEDS = (2024, 7, 90210)
#: the battery's indices per problem type and seed (``tests/battery.py``'s ``--count``)
FULL = 200


def _sha256(a) -> str:
    import numpy as np

    return hashlib.sha256(np.ascontiguousarray(a, dtype="<f8").tobytes()).hexdigest()


def _stage_json(record) -> dict:
    """One stage record without its wall time, in a form any commit's record gives."""
    if hasattr(record, "to_json"):
        d = record.to_json()
    else:  # before StageRecord.to_json: a dataclass
        from dataclasses import asdict

        d = asdict(record)
        d["stage"] = getattr(record.stage, "value", str(record.stage))
    d = {k: v for k, v in d.items() if k != "seconds"}
    return json.loads(json.dumps(d, sort_keys=True, default=list))


def _fingerprint(sol) -> dict:
    """Node times, node states (sha256 of their bytes), stages, iterations, residuals."""
    tr = sol.trajectory
    return {
        "ok": True,
        "shape": list(tr.states.shape),
        "t_sha256": _sha256(tr.t),
        "states_sha256": _sha256(tr.states),
        "stages": [_stage_json(r) for r in getattr(sol, "stages", ())],
        "iterations": int(sol.iterations),
        "residual_history": [float(r).hex() for r in sol.residual_history],
    }


def _failure(e: BaseException) -> dict:
    return {
        "ok": False,
        "error": type(e).__name__,
        "best_residual": float(getattr(e, "best_residual", float("nan"))).hex(),
        "stages": [_stage_json(r) for r in getattr(e, "stages", ())],
    }


def _attempt(make) -> dict:
    """``make()``'s solution's fingerprint, or its failure's (never raises for a solve)."""
    try:
        return _fingerprint(make())
    except KeyboardInterrupt:
        raise
    except Exception as e:  # a problem an older commit lacks is a difference, not a crash
        out = _failure(e)
        if not isinstance(e, (RuntimeError, TimeoutError)):
            out["traceback"] = traceback.format_exception_only(type(e), e)[-1].strip()
        return out


def paper_cases(time_limit: float | None) -> dict:
    """The paper's and the waypoint scenario's solves (see the module docstring)."""
    from sasaki import experiment, scenario
    from sasaki.bvp import solve_bvp

    P = scenario.PAPER
    lim = {"time_limit": time_limit}
    plan_lim = {} if time_limit is None else lim  # plan(time_limit=) is newer than plan
    out = {}
    solved = {}

    def plan(nominal):
        solved[nominal] = experiment.plan(P, nominal, **plan_lim)
        return solved[nominal]

    for nominal in scenario.NOMINALS:
        out[f"paper/plan/{nominal}"] = _attempt(lambda n=nominal: plan(n))
    d = dict(P.bvp_data(), C=P.C, K=P.K, **lim)
    for name, kw in (("cubic", lambda: {"initial": solved.get("cubic")}),
                     ("flat", dict), ("flat, 1 segment", lambda: {"segments": 1})):
        out[f"paper/optimum/min_command[{name}]"] = _attempt(
            lambda kw=kw: solve_bvp("min_command", **d, **kw()))
    R0 = P.R0 @ P.offset_rotation
    Om0 = R0.T @ P.R0 @ P.Omega0 + P.offset_Omega
    out["paper/optimum/min_command_mixed"] = _attempt(
        lambda: solve_bvp("min_command_mixed", **{**d, "R0": R0, "Omega0": Om0}, tau0=P.tau0))
    way = scenario.load(REPO / "scenarios" / "waypoints.toml")
    for nominal in way.nominals:
        out[f"waypoints/spline/{nominal}"] = _attempt(
            lambda n=nominal: experiment.plan(way, n, **plan_lim))
    return out


def _battery_module():
    spec = importlib.util.spec_from_file_location("_battery", REPO / "tests" / "battery.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # its dataclasses look their module up there
    spec.loader.exec_module(mod)
    return mod


def _end_names(solve_bvp) -> dict:
    """``{new: old}`` end-state keywords for a package whose ``solve_bvp`` predates
    ``RT``/``OmegaT`` (the battery's data, from this tree, name them so), else ``{}``."""
    import inspect

    if "RT" in inspect.signature(solve_bvp).parameters:
        return {}
    return {"RT": "R1", "OmegaT": "Omega1"}


def battery_cases(limit: int, time_limit: float | None) -> dict:
    """The battery's first ``limit`` problems of each type and seed."""
    from sasaki.bvp import solve_bvp

    battery = _battery_module()
    names = _end_names(solve_bvp)
    out = {}
    for seed in SEEDS:
        for index in range(limit):
            for name in battery.PROBLEMS:
                d, kw = battery.problem(seed, index, name)
                d = {names.get(k, k): v for k, v in d.items()}
                out[f"battery/{seed}/{index}/{name}"] = _attempt(
                    lambda d=d, kw=kw, name=name: solve_bvp(name, **d, **kw,
                                                            time_limit=time_limit))
    return out


def record(limit: int, time_limit: float | None) -> dict:
    """Every case's fingerprint, with the package that computed them."""
    import sasaki

    cases = {**paper_cases(time_limit), **battery_cases(limit, time_limit)}
    return {"package": str(Path(sasaki.__file__).resolve().parent), "limit": limit,
            "time_limit": time_limit, "cases": cases}


def _rev(rev: str, cwd: Path = REPO) -> str:
    return subprocess.run(["git", "-C", str(cwd), "rev-parse", "--short", rev],
                          capture_output=True, text=True, check=True).stdout.strip()


def _label() -> str:
    """This tree's commit, ``-dirty`` when it has uncommitted changes."""
    dirty = subprocess.run(["git", "-C", str(REPO), "status", "--porcelain",
                            "--untracked-files=no"],
                           capture_output=True, text=True, check=True).stdout.strip()
    return _rev("HEAD") + ("-dirty" if dirty else "")


def export(rev: str, dest: Path) -> Path:
    """``rev``'s tree under ``dest``, laid out as its installed package."""
    dest.mkdir(parents=True)
    archive = subprocess.run(["git", "-C", str(REPO), "archive", rev], capture_output=True,
                             check=True).stdout
    subprocess.run(["tar", "-x", "-C", str(dest)], input=archive, check=True)
    for sub in ("derive", "generated", "templates", "scenarios"):
        if (dest / sub).is_dir() and not (dest / "sasaki" / sub).exists():
            (dest / "sasaki" / sub).symlink_to(Path("..") / sub)
    return dest


def record_commit(rev: str, out: Path, limit: int, time_limit: float | None) -> Path:
    """Record ``rev`` (exported) in a subprocess importing its package; returns ``out``."""
    with tempfile.TemporaryDirectory() as tmp:
        root = export(rev, Path(tmp) / "tree")
        env = dict(os.environ, PYTHONPATH=str(root))
        cmd = [sys.executable, str(Path(__file__).resolve()), "--limit", str(limit),
               "--out", str(out), "--expect-package", str(root / "sasaki")]
        if time_limit is not None:
            cmd += ["--time-limit", str(time_limit)]
        subprocess.run(cmd, env=env, cwd=root, check=True)
    return out


def compare(a: dict, b: dict) -> list[str]:
    """Every difference between two records' cases, one line each."""
    diffs = []
    ca, cb = a["cases"], b["cases"]
    for key in sorted(set(ca) | set(cb)):
        if key not in ca or key not in cb:
            diffs.append(f"{key}: only in {'A' if key in ca else 'B'}")
            continue
        for f in sorted(set(ca[key]) | set(cb[key])):
            va, vb = ca[key].get(f), cb[key].get(f)
            if va != vb:
                diffs.append(f"{key}: {f}: {_short(va)} != {_short(vb)}")
    return diffs


def _short(v, n: int = 160) -> str:
    s = json.dumps(v, sort_keys=True)
    return s if len(s) <= n else s[:n] + "..."


def _write(data: dict, out: Path) -> None:
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    print(f"{len(data['cases'])} cases -> {out}")


def _report(pa: Path, pb: Path) -> int:
    a, b = (json.loads(p.read_text(encoding="utf-8")) for p in (pa, pb))
    diffs = compare(a, b)
    for line in diffs:
        print(line)
    print(f"{len(diffs)} difference(s) in {len(set(a['cases']) | set(b['cases']))} cases "
          f"({pa.name} vs {pb.name})")
    return 1 if diffs else 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    g = ap.add_mutually_exclusive_group()
    g.add_argument("--commit", metavar="REV", help="record REV, exported with git archive")
    g.add_argument("--against", metavar="REV", help="record this tree and REV, and compare")
    g.add_argument("--compare", nargs=2, metavar=("A", "B"), type=Path)
    ap.add_argument("--limit", type=int, default=20, help="battery indices per type and seed")
    ap.add_argument("--full", action="store_true", help=f"all {FULL} battery indices")
    ap.add_argument("--time-limit", type=float, default=None, help="seconds per solve")
    ap.add_argument("--out", type=Path, help="the JSON file (default: benchmarks/results/)")
    ap.add_argument("--expect-package", type=Path, help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.limit < 0:
        ap.error(f"--limit must be >= 0, got {a.limit}")
    limit = FULL if a.full else a.limit
    if a.compare:
        return _report(*a.compare)
    if a.commit or a.against:
        rev = a.commit or a.against
        path = record_commit(rev, a.out if a.commit and a.out else
                             RESULTS / f"bit_identity-{_rev(rev)}.json", limit, a.time_limit)
        if a.commit:
            return 0
        here = RESULTS / f"bit_identity-{_label()}.json"
        if here == path:  # this tree is REV: its record beside REV's, not over it
            here = here.with_name(f"{here.stem}-worktree.json")
        _write(record(limit, a.time_limit), here)
        return _report(path, here)
    data = record(limit, a.time_limit)
    if a.expect_package and Path(data["package"]) != a.expect_package.resolve():
        print(f"recorded {data['package']}, not {a.expect_package}", file=sys.stderr)
        return 1
    _write(data, a.out or RESULTS / f"bit_identity-{_label()}.json")
    return 0


if __name__ == "__main__":
    sys.exit(main())
