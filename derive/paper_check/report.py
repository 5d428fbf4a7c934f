"""Running the checks, and the report: ``generated/paper_check.{json,md}``."""

from __future__ import annotations

import time
from collections.abc import Sequence
from functools import cache

from .checks import CHECKS, LABELS

_KEYS = ("label", "verdict", "convention", "residual", "corrected_latex")


@cache
def check(label: str) -> dict:
    """The computed verdict of one label (deterministic: seeded by its position)."""
    t = time.perf_counter()
    out = CHECKS[label](1 + 100 * LABELS.index(label))
    out.setdefault("detail", {})["seconds"] = round(time.perf_counter() - t, 2)
    return out


def run(labels: Sequence[str] = LABELS) -> list[dict]:
    """Every verdict, in the order of the report's table.

    Each dict has the keys ``label, verdict, convention, residual,
    corrected_latex`` and, additionally, ``paper_latex`` and ``detail``
    (readings checked, their residuals, time-rescaling weights, timings).
    """
    out = []
    for lab in LABELS:
        if lab in labels:
            r = dict(check(lab))
            r["detail"] = dict(r["detail"])
            r["detail"].pop("seconds", None)  # keep run() output deterministic
            out.append({k: r[k] for k in (*_KEYS, "paper_latex", "detail")})
    return out


def _md_escape(s: str) -> str:
    return s.replace("|", r"\|")


def to_markdown(results: Sequence[dict]) -> str:
    """A table: label, verdict, convention, corrected equation."""
    lines = [
        "| label | verdict | convention | corrected equation |",
        "|---|---|---|---|",
    ]
    for r in results:
        named = (r.get("detail") or {}).get("corrected_equations")
        if named:
            corr = "; ".join(f"{n}: ${t}$" for n, t in named.items())
        elif r.get("corrected_latex"):
            corr = "; ".join(f"${p.strip()}$" for p in r["corrected_latex"].split(r" \\ "))
        else:
            corr = "—"
        conv = r.get("convention") or "—"
        lines.append(
            f"| `{r['label']}` | {r['verdict']} | {_md_escape(conv)} | {_md_escape(corr)} |"
        )
    return "\n".join(lines) + "\n"
