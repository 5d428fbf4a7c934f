"""``python -m sasaki.derive --timings``: the CPU seconds of each unit, by phase.

* Phases are exclusive (a phase inside another counts once) and, with
  ``other``, sum to the unit's CPU time.
* The table has its columns, one row per unit computed plus the driver's,
  and its rows sum to its ``total`` row within rounding, on one lane (units
  in this process) and on two (units in lane processes).
* The CLI prints it on stdout after the run.
"""

from __future__ import annotations

import pytest

pytest.importorskip("sympy")
pytest.importorskip("jinja2")

from sasaki.derive import __main__ as cli  # noqa: E402
from sasaki.derive import driver, timings  # noqa: E402


def _spin(n: int) -> int:
    """CPU work by an iteration budget (never by the clock)."""
    s = 0
    for i in range(n):
        s += i * i % 7
    return s


def _nested() -> int:
    with timings.phase("verify"):
        _spin(200_000)
        with timings.phase("derivation"):
            _spin(200_000)
    return _spin(100_000)


def test_phases_are_exclusive_and_sum_to_the_cpu_time():
    value, t = timings.timed(_nested)
    assert value == _spin(100_000)
    assert set(t.phases) == {"verify", "derivation", "other"}
    assert all(v > 0 for v in t.phases.values()), t.phases
    assert sum(t.phases.values()) == pytest.approx(t.cpu, abs=1e-9)
    assert t.cpu <= t.wall + 0.05  # one thread: CPU time cannot exceed wall by much


def test_an_unknown_phase_is_refused():
    with pytest.raises(ValueError, match="unknown phase 'cse2'"):
        with timings.phase("cse2"):
            pass


def _parse(text: str) -> tuple[list[str], dict[str, list[float]]]:
    rows = [ln for ln in text.splitlines() if ln.startswith("| ")]
    head = [c.strip() for c in rows[0].strip("|").split("|")]
    body = {}
    for ln in rows[1:]:
        cells = [c.strip() for c in ln.strip("|").split("|")]
        body[cells[0]] = [float(c) for c in cells[1:]]
    return head, body


def _assert_sums(text: str, units: list[str]) -> None:
    head, body = _parse(text)
    assert head == ["unit", *timings.PHASES, "cpu_s", "wall_s"]
    assert set(body) >= {*units, timings.DRIVER, "total"}
    rows = [v for k, v in body.items() if k != "total"]
    # each cell is rounded to 0.01: the sums agree within half of that per row
    tol = 0.005 * (len(rows) + 1) + 1e-9
    for c in range(len(timings.PHASES) + 1):  # every phase and cpu_s
        assert sum(r[c] for r in rows) == pytest.approx(body["total"][c], abs=tol), head[c + 1]
    for name, r in body.items():  # a row's phases sum to its cpu_s
        assert sum(r[: len(timings.PHASES)]) == pytest.approx(r[-2], abs=tol), name


def _units() -> list[driver.Unit]:
    """Three units with phases, run by the real driver (the real plan takes minutes)."""
    return [driver.Unit(f"theory_check t{i}", str(i), _nested, ()) for i in range(3)]


@pytest.mark.parametrize("workers", [1, 2])
def test_the_table_has_its_columns_and_its_rows_sum_to_the_total(workers):
    import time

    units = _units()
    spent: dict[str, timings.Timing] = {}
    t0, c0, k0 = time.perf_counter(), time.process_time(), timings.children_cpu()
    driver.execute(units, {}, workers, lambda *a: None, spent=spent)
    timings.account(spent, time.process_time() - c0, timings.children_cpu() - k0,
                    time.perf_counter() - t0)
    assert set(spent) >= {u.name for u in units}
    assert (timings.LANES in spent) == (workers > 1)
    text = timings.table(spent, timings.machine())
    assert "load average" in text.splitlines()[0]
    _assert_sums(text, [u.name for u in units])


def test_the_cli_prints_the_table_of_a_real_run(monkeypatch, tmp_path, capsys):
    """``--timings`` after a run of the driver (on small units: the full plan takes minutes)."""
    units = _units()

    def render_all(log, workers, store, spent):
        values = driver.execute(units, {}, workers or 1, log, spent=spent)
        return {"knot_conditions.json": str(sorted(values))}

    monkeypatch.setattr(cli, "render_all", render_all)
    assert cli.main(["--out", str(tmp_path), "--no-cache", "--quiet", "--timings",
                     "--workers", "1"]) == 0
    out = capsys.readouterr().out
    assert "1 worker(s)" in out.splitlines()[0]
    _assert_sums(out, [u.name for u in units])
    assert (tmp_path / "knot_conditions.json").exists()
