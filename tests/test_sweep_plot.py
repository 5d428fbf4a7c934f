"""``sasaki sweep plot``: which axes, what a cell of a grid drawn in fewer axes shows, units."""
from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pyarrow")
pytest.importorskip("pandas")
pytest.importorskip("matplotlib")

from sasaki import sweep  # noqa: E402
from sasaki.cli import main  # noqa: E402

#: a 2 x 2 x 2 grid whose first axis is not the alphabetically first
SPEC = """
[sweep]
base = "paper"
nominals = ["natural_quintic_tension", "cubic"]
[set]
"output.samples" = 101
[grid]
"nominal.eps2" = { values = [0.3, 2.0] }
"actuator.C" = { values = [0.75, 1.5] }
"maneuver.T" = { values = [2.0, 6.0] }
"""
METRIC = "u_L2_J"


@pytest.fixture(scope="module")
def store(tmp_path_factory):
    out = tmp_path_factory.mktemp("plot") / "store"
    sweep.run(sweep.loads_spec(SPEC), out, workers=0, progress=False)
    return out


def _rel(df) -> np.ndarray:
    q, c = df[f"natural_quintic_tension.{METRIC}"].to_numpy(), df[f"cubic.{METRIC}"].to_numpy()
    return (q - c) / c


def _cells(fig) -> np.ndarray:
    """The heat map's values, rows y (actuator.C), columns x (nominal.eps2)."""
    return np.ma.filled(fig.axes[0].collections[0].get_array(), np.nan).reshape(2, 2)


def _expected(df, T: float | None) -> np.ndarray:
    """Per cell the median over T (or the value at ``T``), from the table itself."""
    rel = _rel(df)
    Z = np.empty((2, 2))
    for j, C in enumerate((0.75, 1.5)):
        for i, e in enumerate((0.3, 2.0)):
            m = (df["actuator.C"] == C) & (df["nominal.eps2"] == e)
            if T is not None:
                m &= df["maneuver.T"] == T
            Z[j, i] = np.median(rel[m.to_numpy()])
    return Z


def test_the_default_axes_are_the_specs_first_two_with_units(store):
    from sasaki.sweep.plot import figure

    fig = figure(store, METRIC)
    ax = fig.axes[0]
    assert ax.get_xlabel() == "nominal.eps2" and ax.get_ylabel() == "actuator.C (s)"
    one = figure(store, METRIC, axes=("maneuver.T",))
    assert one.axes[0].get_xlabel() == "maneuver.T (s)"


def test_a_cell_is_the_median_over_the_axes_not_drawn_and_says_so(store):
    from sasaki.sweep.plot import figure

    df = sweep.load(store)
    fig = figure(store, METRIC)
    Z = _cells(fig)
    np.testing.assert_allclose(Z, _expected(df, None), rtol=1e-12)
    # neither T's values alone: both count
    for T in (2.0, 6.0):
        assert not np.allclose(Z, _expected(df, T), rtol=1e-6)
    assert fig.axes[1].get_ylabel().startswith("median over 2 points (maneuver.T) of ")


def test_where_fixes_an_axis_not_drawn(store):
    from sasaki.sweep.plot import figure

    df = sweep.load(store)
    for T in (2.0, 6.0):
        fig = figure(store, METRIC, where={"maneuver.T": T})
        np.testing.assert_array_equal(_cells(fig), _expected(df, T))
        assert not fig.axes[1].get_ylabel().startswith("median")
        assert f"maneuver.T = {T:g}" in fig.axes[0].get_title()


def test_curves_are_medians_over_the_other_axes(store):
    from sasaki.sweep.plot import figure

    df = sweep.load(store)
    ax = figure(store, METRIC, axes=("maneuver.T",)).axes[0]
    assert ax.get_title() == "median over 4 points (nominal.eps2, actuator.C)"
    for line, n in zip(ax.get_lines(), ("natural_quintic_tension", "cubic")):
        want = [np.median(df[df["maneuver.T"] == T][f"{n}.{METRIC}"]) for T in (2.0, 6.0)]
        np.testing.assert_allclose(line.get_ydata(), want, rtol=1e-12)


@pytest.mark.parametrize("args, says", [
    (["--where", "maneuver.T=3"], "no point has that value; maneuver.T takes 2, 6"),
    (["--where", "maneuver.T"], "expected AXIS=NUMBER"),
    (["--where", "nominal.eps2=0.3"], "nominal.eps2 is drawn"),
    (["--axes", "nominal.eps1"], "no column 'nominal.eps1'"),
    (["--axes", "nominal.eps2", "actuator.C", "maneuver.T"], "one or two distinct axes"),
])
def test_cli_refuses_a_bad_where_or_axis_in_one_line(store, tmp_path, capsys, args, says):
    assert main(["sweep", "plot", str(store), *args, "--out", str(tmp_path / "f")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and says in err[0]
    assert not (tmp_path / "f.png").exists()


def test_cli_where_writes_the_figure(store, tmp_path, capsys):
    assert main(["sweep", "plot", str(store), "--where", "maneuver.T=2",
                 "--out", str(tmp_path / "f")]) == 0
    assert (tmp_path / "f.png").stat().st_size > 1000 and (tmp_path / "f.pdf").is_file()


def test_a_cell_with_a_failed_point_shows_how_many_points_it_has(tmp_path):
    from sasaki.sweep.plot import figure

    # at C = 0.25 the T = 6 run is not resolved on 101 samples: a failed row
    sweep.run(sweep.loads_spec(SPEC.replace("0.75, 1.5", "0.25, 1.5")), tmp_path / "s",
              workers=0, progress=False)
    df = sweep.load(tmp_path / "s")
    failed = df[df["status"] != "ok"]
    assert len(failed) and set(failed["actuator.C"]) == {0.25}
    ax = figure(tmp_path / "s", METRIC).axes[0]
    shown = {(t.get_position(), t.get_text()) for t in ax.texts}
    for e in (0.3, 2.0):
        ok = df[(df["nominal.eps2"] == e) & (df["actuator.C"] == 0.25) & (df["status"] == "ok")]
        assert ((e, 0.25), str(len(ok))) in shown
        assert ((e, 1.5), "2") in shown


#: random samples: eps2 log-spaced (a log axis, binned in log10), C linear, eps1 evenly
#: from near 0 (a span of decades, yet linear: as the spec samples it), T not drawn; 40
#: uniform points leave some of the 64 bins empty and fill the others unevenly
RANDOM = """
[sweep]
base = "paper"
nominals = ["natural_quintic_tension", "cubic"]
[set]
"output.samples" = 101
[random]
method = "uniform"
count = 40
seed = 3
[random.axes]
"nominal.eps2" = { range = [0.1, 3.0], spacing = "log" }
"actuator.C" = { range = [0.5, 1.5] }
"maneuver.T" = { range = [2.0, 6.0] }
"nominal.eps1" = { range = [0.0001, 0.05] }
"""


@pytest.fixture(scope="module")
def random_store(tmp_path_factory):
    out = tmp_path_factory.mktemp("plot") / "random"
    sweep.run(sweep.loads_spec(RANDOM), out, workers=0, progress=False)
    return out


def _binned_by_pandas(df, axes, bins: int) -> tuple[np.ndarray, np.ndarray]:
    """The median of (a - b) / b and the count per bin (rows the second axis), by
    ``pandas.cut`` (equal width over the points' range; eps2 in log10) and groupby."""
    import pandas as pd

    ok = df["status"] == "ok"
    bx, by = (pd.cut(np.log10(df[a]) if a == "nominal.eps2" else df[a], bins, labels=False)
              for a in axes)
    rel = pd.Series(_rel(df), index=df.index)[ok]
    groups = rel.groupby([by[ok], bx[ok]])
    Z, N = np.full((bins, bins), np.nan), np.zeros((bins, bins), dtype=int)
    for (j, i), v in groups.median().items():
        Z[j, i] = v
    for (j, i), v in groups.size().items():
        N[j, i] = v
    return Z, N


@pytest.mark.parametrize("axes, bins, scales", [
    (None, None, ("log", "linear")),  # the spec's first two: eps2, C
    (None, 3, ("log", "linear")),
    (("nominal.eps1", "nominal.eps2"), None, ("linear", "log")),
])
def test_a_random_designs_heat_map_is_the_median_per_bin(random_store, axes, bins, scales):
    from sasaki.sweep.plot import figure

    df = sweep.load(random_store)
    assert (df["status"] == "ok").all()
    assert df["nominal.eps1"].max() / df["nominal.eps1"].min() > 10
    n = bins or 8
    fig = figure(random_store, METRIC, axes=axes, bins=bins)  # the default kind: heat
    ax = fig.axes[0]
    Z = np.ma.filled(ax.collections[0].get_array(), np.nan).reshape(n, n)
    axes = axes or ("nominal.eps2", "actuator.C")
    want, count = _binned_by_pandas(df, axes, n)
    np.testing.assert_allclose(Z, want, rtol=1e-12)  # NaN where the other is NaN
    assert (ax.get_xscale(), ax.get_yscale()) == scales
    rest = [a for a in ("actuator.C", "maneuver.T", "nominal.eps1") if a not in axes]
    assert fig.axes[1].get_ylabel().splitlines()[1] == (
        f"median of a bin's {count[count > 0].min()}-{count.max()} points; "
        f"{', '.join(rest)} varying")
    # every bin with points shows its count (they differ), an empty one nothing
    shown = sorted(ax.texts, key=lambda t: (t.get_position()[1], t.get_position()[0]))
    assert [int(t.get_text()) for t in shown] == [int(c) for c in count.ravel() if c]
    if bins is None:
        assert (count == 0).any() and len(set(count[count > 0])) > 1


def test_the_scatter_of_a_random_design_is_an_option(random_store, tmp_path):
    from sasaki.sweep.plot import figure

    ax = figure(random_store, METRIC, kind="scatter").axes[0]
    assert sum(len(c.get_offsets()) for c in ax.collections) == 40 and not ax.texts
    assert main(["sweep", "plot", str(random_store), "--kind", "scatter", "--out",
                 str(tmp_path / "s")]) == 0
    assert main(["sweep", "plot", str(random_store), "--bins", "4", "--out",
                 str(tmp_path / "h")]) == 0
    assert (tmp_path / "s.png").stat().st_size > 1000 and (tmp_path / "h.pdf").is_file()


@pytest.mark.parametrize("value, says", [
    ("0", "--bins 0: give a whole number of bins per axis from 1 to 100, e.g. --bins 8"),
    ("2.5", "--bins 2.5: give a whole number"),
    ("many", "--bins many: give a whole number"),
    ("101", "--bins 101: give a whole number of bins per axis from 1 to 100"),
])
def test_cli_refuses_a_bad_bins_in_one_line(random_store, tmp_path, capsys, value, says):
    assert main(["sweep", "plot", str(random_store), "--bins", value,
                 "--out", str(tmp_path / "f")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and says in err[0]
    assert not (tmp_path / "f.png").exists()


def test_bins_on_a_figure_without_bins_is_refused(store, random_store, capsys):
    for where, args, drawn in ((store, [], "a grid's heat map"),
                               (random_store, ["--kind", "scatter"], "a scatter")):
        assert main(["sweep", "plot", str(where), "--bins", "4", *args]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and f"this figure is {drawn}; drop --bins" in err[0]
