"""Command line interface: ``sasaki <command>`` (also ``python -m sasaki.cli``).

Minimal for now; subcommands that are not implemented yet say so and exit
with status 2.
"""
from __future__ import annotations

import argparse
import importlib.util
import subprocess
import sys
from pathlib import Path

__all__ = ["main", "build_parser"]

NOT_IMPLEMENTED = 2


def _not_implemented(args: argparse.Namespace) -> int:
    print(f"sasaki {args.command}: not implemented yet", file=sys.stderr)
    return NOT_IMPLEMENTED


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
        return 1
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
        return NOT_IMPLEMENTED
    cmd = [sys.executable, "-m", "sasaki.derive", *args.derive_args]
    return subprocess.call(cmd)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="sasaki",
        description="Derive, check and run the dynamics of the generalized Sasaki metric on SO(3).",
    )
    sub = parser.add_subparsers(dest="command", metavar="command")

    p = sub.add_parser(
        "derive",
        help="regenerate generated/ from the symbolic derivation",
        description="Run python -m sasaki.derive; further arguments (e.g. --check) are passed on.",
    )
    p.set_defaults(func=_cmd_derive)

    p = sub.add_parser("check", help="print the paper check report (generated/paper_check.md)")
    p.set_defaults(func=_cmd_check)

    p = sub.add_parser("paper", help="run the paper's experiment end to end (not implemented yet)")
    p.add_argument("--out", default="results/paper", help="output directory")
    p.set_defaults(func=_not_implemented)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    if args.command == "derive":
        args.derive_args = extra
    elif extra:
        parser.error(f"unrecognized arguments: {' '.join(extra)}")
    if args.command is None:
        parser.print_help(sys.stderr)
        return NOT_IMPLEMENTED
    return int(args.func(args))


if __name__ == "__main__":
    sys.exit(main())
