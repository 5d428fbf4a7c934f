"""One name means one problem: a nominal is named by its problem of ``sasaki.bvp.problems``.

The paper's nominal, the natural quintic in tension, is ``natural_quintic_tension``
in scenarios, the CLI, sweeps and every output; ``quintic_tension`` is the clamped
problem of ``solve_bvp``.  The old nominal name is read, for one release, as the new
one with a deprecation warning (one stderr line in the CLI), and a sweep store
written under it is read under the new one.
"""
from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

import sasaki
from sasaki import scenario as S
from sasaki.bvp.problems import get_problem
from sasaki.cli import main

OLD, NEW = "quintic_tension", "natural_quintic_tension"


def _deprecation_lines(err: str) -> list[str]:
    return [line for line in err.splitlines() if "deprecated" in line]


def _paper_toml(*trajectories: str, samples: int = 1001) -> str:
    """The built-in paper scenario as TOML, with these trajectories."""
    text = S.to_toml(S.PAPER)
    names = ", ".join(f'"{n}"' for n in trajectories)
    text = text.replace(f'trajectories = ["{NEW}", "cubic"]', f"trajectories = [{names}]")
    assert f"trajectories = [{names}]" in text
    return text.replace("samples = 1001", f"samples = {samples}")


# ---------------------------------------------------------------- the names
def test_every_nominal_is_named_by_its_problem():
    """NOMINALS and SPLINES key each nominal by the problem solved for it, and the
    natural quintic's problem leaves W1 free at the ends (the clamped one gives it)."""
    assert set(S.NOMINALS) == {NEW, "cubic", "min_command"}
    assert all(problem == n for n, (problem, _) in S.NOMINALS.items())
    assert all(problem == n for n, problem in S.SPLINES.items())
    assert "W1" in get_problem(NEW).unknown and "W1" not in get_problem(OLD).unknown
    assert S.PAPER.nominals == (NEW, "cubic")
    assert S.RENAMED_NOMINALS == {OLD: NEW}
    assert issubclass(sasaki.SasakiDeprecationWarning, DeprecationWarning)


def test_the_shipped_scenarios_and_studies_use_the_new_name():
    from sasaki.sweep.studies import BUILTIN

    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)  # no old name anywhere
        for name, sc in S.BUILTIN.items():
            assert OLD not in sc.nominals, name
        import sasaki.sweep as sweep

        for name, text in BUILTIN.items():
            assert NEW in sweep.loads_spec(text, name).nominals


# ---------------------------------------------------------------- the old name in Python
def test_a_scenario_file_with_the_old_name_reads_as_the_new():
    with pytest.warns(DeprecationWarning, match=f"'{OLD}' is now called '{NEW}'"):
        sc = S.loads(_paper_toml(OLD, "cubic"), "old.toml")
    assert sc.nominals == (NEW, "cubic")
    assert sc == S.PAPER
    with pytest.warns(DeprecationWarning, match=NEW):
        assert S.PAPER.with_(nominals=[OLD]).nominals == (NEW,)


def test_the_old_name_and_the_new_give_the_same_data_and_tracking_run():
    from sasaki.experiment import plan
    from sasaki.tracking import simulate

    with pytest.warns(DeprecationWarning, match=NEW):
        old = S.PAPER.bvp_data(OLD)
    new = S.PAPER.bvp_data(NEW)
    assert old.keys() == new.keys() and {"eps1", "eps2"} <= set(new)
    sc = S.PAPER.with_(samples=201)
    with pytest.warns(DeprecationWarning, match=NEW):
        sol_old = plan(sc, OLD)
    sol = plan(sc, NEW)
    assert sol_old.problem == sol.problem == NEW
    assert np.array_equal(sol_old.y0, sol.y0)
    with pytest.warns(DeprecationWarning, match=NEW):
        r_old = simulate(sc, OLD, sol.y0)
    r = simulate(sc, NEW, sol.y0)
    assert r_old.nominal == r.nominal == NEW
    assert np.array_equal(r_old.states, r.states)


def test_a_sweep_spec_with_the_old_name_has_the_new_columns():
    import sasaki.sweep as sweep
    from sasaki.sweep.point import columns

    text = f"""
[sweep]
base = "paper"
nominals = ["{OLD}", "cubic"]
[grid]
"actuator.C" = {{ values = [0.5] }}
"""
    with pytest.warns(DeprecationWarning, match=NEW):
        spec = sweep.loads_spec(text)
    assert spec.nominals == (NEW, "cubic")
    cols = columns(spec.axes, spec.nominals)
    assert f"{NEW}.M_L2_J" in cols and not [c for c in cols if c.startswith(f"{OLD}.")]


# ---------------------------------------------------------------- the old name in the CLI
def test_the_cli_prints_one_line_for_an_old_name_in_a_scenario_file(tmp_path, capsys):
    f = tmp_path / "old.toml"
    f.write_text(_paper_toml(OLD, "cubic"))
    assert main(["scenario", "show", str(f)]) == 0
    out, err = capsys.readouterr()
    assert f'trajectories = ["{NEW}", "cubic"]' in out
    lines = err.splitlines()
    assert len(lines) == 1 and _deprecation_lines(err) == lines, err
    assert lines[0].startswith("sasaki scenario: deprecated: ") and f"'{NEW}'" in lines[0]


def test_plan_takes_the_old_nominal_name_with_one_line(tmp_path, capsys):
    out = tmp_path / "q.npz"
    assert main(["plan", "--nominal", OLD, "--out", str(out), "--quiet"]) == 0
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "--nominal" in err and f"'{NEW}'" in err, err
    from sasaki.bvp import load_solution

    assert load_solution(out).problem == NEW
    assert main(["plan", "--out", str(tmp_path / "default.npz"), "--quiet"]) == 0
    assert capsys.readouterr().err == ""  # the default is the new name
    assert load_solution(tmp_path / "default.npz").problem == NEW


def test_a_sweep_spec_with_the_old_name_runs_with_one_line(tmp_path, capsys):
    pytest.importorskip("pyarrow")
    pytest.importorskip("pandas")
    import sasaki.sweep as sweep

    spec = tmp_path / "old.toml"
    spec.write_text(_GRID.format(first=OLD))
    out = tmp_path / "store"
    assert main(["sweep", str(spec), "--out", str(out), "--workers", "0", "--quiet"]) == 0
    err = capsys.readouterr().err
    assert len(err.splitlines()) == len(_deprecation_lines(err)) == 1, err
    assert "sweep.nominals" in err and f"'{NEW}'" in err
    df = sweep.load(out)
    assert len(df) == 4 and (df["status"] == "ok").all()
    assert f"{NEW}.M_L2_J" in df.columns and not [c for c in df if c.startswith(f"{OLD}.")]
    assert df.attrs["manifest"]["spec"]["nominals"] == [NEW, "cubic"]


def test_a_run_writes_the_new_name_everywhere(tmp_path, capsys):
    """summary.json's keys, the per-nominal files and summary.md's table label."""
    f = tmp_path / "old.toml"
    f.write_text(_paper_toml(OLD, "cubic", samples=201))
    out = tmp_path / "run"
    assert main(["simulate", "--scenario", str(f), "--out", str(out), "--no-plots",
                 "--quiet"]) == 0
    assert len(_deprecation_lines(capsys.readouterr().err)) == 1
    s = json.loads((out / "summary.json").read_text())
    assert {NEW, "cubic"} <= set(s) and OLD not in s
    assert s["nominal_solutions"][NEW]["problem"] == NEW
    assert s["scenario"]["nominal"]["trajectories"] == [NEW, "cubic"]
    assert len(s["paper_claims"]) == 4  # both nominals found under their names
    names = {p.name for p in out.iterdir()}
    assert {f"nominal_{NEW}.npz", f"tracking_{NEW}.csv"} <= names
    assert not {f"nominal_{OLD}.npz", f"tracking_{OLD}.csv"} & names
    assert f"| quantity | {NEW} | cubic |" in (out / "summary.md").read_text()


# ---------------------------------------------------------------- a store under the old name
_GRID = """
[sweep]
base = "paper"
nominals = ["{first}", "cubic"]
[set]
"output.samples" = 101
[grid]
"actuator.C" = {{ values = [0.5, 1.0] }}
"nominal.eps2" = {{ values = [0.5, 1.0] }}
"""


def _old_store(tmp_path):
    """A store as the sasaki before the rename wrote it: its spec and columns name the
    natural quintic ``quintic_tension`` (the same writer, the rows computed here)."""
    import hashlib

    pytest.importorskip("pyarrow")
    pytest.importorskip("pandas")
    import sasaki.sweep as sweep
    from sasaki.sweep.point import columns, run_point
    from sasaki.sweep.run import axis_types, manifest
    from sasaki.sweep.store import Store

    spec = sweep.loads_spec(_GRID.format(first=NEW))
    rows = [run_point(spec, i) for i in range(len(spec.points))]

    def old(name: str) -> str:
        return OLD + name[len(NEW):] if name.startswith(f"{NEW}.") else name

    doc = json.loads(json.dumps(spec.doc).replace(f'"{NEW}"', f'"{OLD}"'))
    m = manifest(spec)
    m["spec"] = doc
    m["fingerprint"] = hashlib.sha256(json.dumps(doc, sort_keys=True, separators=(
        ",", ":")).encode()).hexdigest()
    m["tolerances"]["bvp_step_tol"] = {OLD if n == NEW else n: v
                                       for n, v in m["tolerances"]["bvp_step_tol"].items()}
    cols = {old(c): t for c, t in columns(spec.axes, spec.nominals).items()}
    out = tmp_path / "old"
    with Store(out, m, cols, axis_types(spec)) as store:
        store.write([{old(k): v for k, v in r.items()} for r in rows])
    assert json.loads((out / "manifest.json").read_text())["spec"]["nominals"] == [OLD, "cubic"]
    return out, rows


def test_an_old_store_loads_and_plots_under_the_new_name(tmp_path, capsys):
    import sasaki.sweep as sweep
    from sasaki.sweep.studies import findings

    out, rows = _old_store(tmp_path)
    with pytest.warns(DeprecationWarning, match=f"old name.*{NEW}"):
        df = sweep.load(out)
    assert not [c for c in df.columns if c.startswith(f"{OLD}.")]
    assert df[f"{NEW}.M_L2_J"].tolist() == [r[f"{NEW}.M_L2_J"] for r in rows]
    assert df.attrs["manifest"]["spec"]["nominals"] == [NEW, "cubic"]
    with pytest.warns(DeprecationWarning):
        assert set(findings(sweep.load(out))["wins"]["M_L2_J"]) == {NEW, "cubic"}
    for nominals in ([], ["--nominals", OLD, "cubic"]):
        stem = tmp_path / f"plot{len(nominals)}"
        assert main(["sweep", "plot", str(out), "--metric", "M_L2_J", *nominals,
                     "--out", str(stem)]) == 0
        _, err = capsys.readouterr()
        assert len(_deprecation_lines(err)) == len(err.splitlines()) == 1 + bool(nominals), err
        assert (stem.with_suffix(".png")).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_resuming_an_old_store_is_refused_naming_the_rename(tmp_path):
    import sasaki.sweep as sweep

    out, _ = _old_store(tmp_path)
    spec = sweep.loads_spec(_GRID.format(first=NEW))
    with pytest.raises(sweep.StoreError, match=f"old name.*{NEW}.*--force"):
        sweep.run(spec, out, workers=0, progress=False)
