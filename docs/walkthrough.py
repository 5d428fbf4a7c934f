"""Follow the README from a clean environment, step by step, as a new user would.

1. ``git clone`` the repository (by default the one this script is in: its
   committed ``HEAD``, not the working tree) into a scratch directory;
2. ``python -m venv`` a fresh virtual environment there;
3. ``pip install /path/to/sasaki``, the README's install into an existing
   environment, with the clone's path (the dependencies come from the package
   index, through pip);
4. run the README's Python example, as pasted, from a folder outside the
   clone (so only the installed package can be imported), and check that it
   prints what the README says it prints (with an empty C build cache,
   ``$SASAKI_CACHE_DIR``, so it compiles as a new user's first run does);
5. run the same example on the user's own rotations (five random ones, and
   their own times) and check that the spline meets them and is never
   costlier than scipy's ``RotationSpline``.

Usage::

    python docs/walkthrough.py [--source PATH_OR_URL] [--keep DIR]

Prints one line per step with its wall time; exits 0 when every step
passed, 1 when one failed (its output is printed), 2 for bad usage.
``tests/test_docs.py`` runs it (marked ``slow``: ``make test-slow``).
"""
from __future__ import annotations

import argparse
import ast
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
FENCE = re.compile(r"^```(\w*)\n(.*?)^```", re.M | re.S)
#: the README's install into an existing environment, with the clone's path
INSTALL = "pip install /path/to/sasaki"
#: the user's own rotations: five random attitudes and their own times
OWN_ROTATIONS = {"times": "times = np.array([0.0, 0.8, 2.0, 3.1, 4.0])  # s\n",
                 "rots": "rots = Rotation.random(5, random_state=20261224)\n"}
PRINTED = re.compile(r"RotationSpline ([\d.]+), Riemannian cubic ([\d.]+)")


class StepError(RuntimeError):
    """A step of the walkthrough failed; the message holds its output."""


def _run(cmd: list[str], cwd: Path, env: dict[str, str], timeout: float = 240) -> str:
    proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=timeout)
    if proc.returncode != 0:
        raise StepError(f"{' '.join(cmd)} exited {proc.returncode}:\n"
                        f"{proc.stdout[-3000:]}{proc.stderr[-3000:]}")
    return proc.stdout


def readme_example(readme: str) -> str:
    """The README's one Python example, as a user would paste it.

    Parameters
    ----------
    readme : str
        The text of ``README.md``.

    Returns
    -------
    str
        The source of its one ``python`` fenced block.
    """
    blocks = [body for lang, body in FENCE.findall(readme) if lang == "python"]
    if len(blocks) != 1:
        raise StepError(f"the README has {len(blocks)} Python examples, expected 1")
    if INSTALL not in " ".join(readme.split()):
        raise StepError(f"the README no longer says `{INSTALL}`: update this walkthrough")
    return blocks[0]


def with_own_rotations(example: str) -> str:
    """The example with its ``times`` and ``rots`` replaced by :data:`OWN_ROTATIONS`.

    Parameters
    ----------
    example : str
        The README's example (:func:`readme_example`).

    Returns
    -------
    str
        The same script, its assignments to ``times`` and ``rots`` (located
        by parsing, so a multi-line statement goes whole) replaced.
    """
    lines = example.splitlines(keepends=True)
    spans = {node.targets[0].id: (node.lineno, node.end_lineno)
             for node in ast.parse(example).body
             if isinstance(node, ast.Assign) and len(node.targets) == 1
             and isinstance(node.targets[0], ast.Name) and node.targets[0].id in OWN_ROTATIONS}
    if set(spans) != set(OWN_ROTATIONS):
        raise StepError("the README's example no longer assigns `times` and `rots`")
    for name, (first, last) in sorted(spans.items(), key=lambda kv: -kv[1][0]):
        lines[first - 1:last] = [OWN_ROTATIONS[name]]
    return "".join(lines)


def check_output(out: str, claimed: tuple[float, float] | None) -> tuple[float, float, float]:
    """The example's costs and knot error, checked.

    Parameters
    ----------
    out : str
        What the example printed.
    claimed : tuple of float, optional
        The costs the README says it prints; None for the user's own rotations.

    Returns
    -------
    tuple of float
        ``(RotationSpline's cost, the cubic's cost, the largest knot error)``.
    """
    m, knots = PRINTED.search(out), re.search(r"knots met to (\S+)", out)
    if not (m and knots):
        raise StepError(f"the example printed something else:\n{out}")
    ref, cubic, err = float(m[1]), float(m[2]), float(knots[1])
    if not (cubic <= ref and err < 1e-9):
        raise StepError(f"the spline is costlier or misses a knot:\n{out}")
    if claimed is not None and (ref, cubic) != claimed:
        raise StepError(f"the README claims {claimed}, the example printed:\n{out}")
    return ref, cubic, err


def _claimed(readme: str) -> tuple[float, float]:
    found = re.search(r"It prints `RotationSpline ([\d.]+), Riemannian cubic ([\d.]+)`",
                      " ".join(readme.split()))
    if not found:
        raise StepError("the README no longer says what its example prints")
    return float(found[1]), float(found[2])


def _env(venv: Path, cache: Path) -> dict[str, str]:
    """The user's environment with the fresh venv first on PATH, an empty C build
    cache (so the example compiles as a new user's first run does), and nothing
    that points into a checkout or another environment."""
    env = {k: v for k, v in os.environ.items() if k not in (
        "PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV", "PYTHONSTARTUP", "SASAKI_BACKEND")}
    env.update(PIP_DISABLE_PIP_VERSION_CHECK="1", PIP_NO_INPUT="1", VIRTUAL_ENV=str(venv),
               SASAKI_CACHE_DIR=str(cache),
               PATH=f"{venv / 'bin'}{os.pathsep}{env.get('PATH', '')}", MPLBACKEND="Agg")
    return env


def walk(source: str, scratch: Path, say=print) -> None:
    """Every step in ``scratch``; raises :class:`StepError` at the first that fails.

    Parameters
    ----------
    source : str
        What to ``git clone``: a path or a URL.
    scratch : pathlib.Path
        An empty directory for the clone, the venv and the user's folder.
    say : callable, optional
        Receives one line per finished step.
    """
    clone, venv, work = scratch / "sasaki", scratch / "venv", scratch / "work"
    work.mkdir()
    env = _env(venv, scratch / "cache")
    py = str(venv / "bin" / "python")
    t0 = time.monotonic()

    def done(step: str) -> None:
        say(f"[{time.monotonic() - t0:6.1f} s] {step}")

    _run(["git", "clone", "--quiet", source, str(clone)], scratch, env)
    done(f"git clone {source}")
    _run([sys.executable, "-m", "venv", str(venv)], scratch, env)
    done("python -m venv")
    _run([py, "-m", "pip", "install", "--quiet", str(clone)], work, env, timeout=600)
    done(INSTALL.replace("/path/to/sasaki", str(clone)))
    readme = (clone / "README.md").read_text(encoding="utf-8")
    example = readme_example(readme)
    for name, script, claimed in (("the README's example", example, _claimed(readme)),
                                  ("the example on the user's own rotations",
                                   with_own_rotations(example), None)):
        path = work / "example.py"
        path.write_text(script, encoding="utf-8")
        ref, cubic, err = check_output(_run([py, str(path)], work, env), claimed)
        done(f"{name}: RotationSpline {ref}, Riemannian cubic {cubic}, knots met to {err:.0e}")


def main(argv: list[str] | None = None) -> int:
    """Run the walkthrough; the exit status (0 passed, 1 a step failed)."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n", 1)[0])
    parser.add_argument("--source", default=str(ROOT),
                        help="what to git clone (default: this repository)")
    parser.add_argument("--keep", type=Path, default=None,
                        help="an empty directory to work in, kept afterwards "
                             "(default: a temporary one, removed)")
    args = parser.parse_args(argv)
    if args.keep is not None and args.keep.exists() and any(args.keep.iterdir()):
        parser.error(f"--keep {args.keep} is not empty; name a new or empty directory")
    try:
        if args.keep is not None:
            args.keep.mkdir(parents=True, exist_ok=True)
            walk(args.source, args.keep.resolve())
        else:
            with tempfile.TemporaryDirectory(prefix="sasaki-walkthrough-") as tmp:
                walk(args.source, Path(tmp))
    except (StepError, subprocess.TimeoutExpired) as e:
        print(f"walkthrough failed: {e}", file=sys.stderr)
        return 1
    print("walkthrough passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
