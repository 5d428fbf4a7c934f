"""The minimum-command functional: derivation, identities, boundary problems.

Independent routes:
* the Euler-Poincare form of the generated system is checked against the
  engine's own derivation, exactly (and a corrupted form is caught);
* the plant identities (tau = J W1, u = W2, C taudot + tau = K M) by finite
  differences along generated trajectories;
* the cost re-discretised from R(t), Omega(t) alone (tests/_bvp_helpers.py);
* stationarity and minimality under admissible variations;
* the direct route (CasADi + IPOPT collocation, sasaki.ocp) on the same problems.
"""
from __future__ import annotations

import _bvp_helpers as H
import battery
import numpy as np
import pytest

from sasaki import so3
from sasaki.bvp import solve_bvp
from sasaki.command import command, torque
from sasaki.scenario import PAPER as PAPER_SCENARIO

PAPER = PAPER_SCENARIO.bvp_data()
ACT = {"C": PAPER_SCENARIO.C, "K": PAPER_SCENARIO.K}


def solve(problem, **kw):
    kw.setdefault("system", H.system("min_command"))
    return solve_bvp(problem, **kw)


@pytest.fixture(scope="module")
def paper_mc():
    return {
        "min_command": solve("min_command", **PAPER, **ACT),
        "min_command_clamped": solve("min_command_clamped", **PAPER, **ACT),
    }


# ---------------------------------------------------------------------------
# The derivation
# ---------------------------------------------------------------------------
@pytest.mark.xdist_group("derive")
def test_euler_poincare_form_equals_the_engine():
    from sasaki.derive import min_command
    from sasaki.derive.pipeline import derive

    assert min_command.verify(derive, ("rational0", "identity"), points=2) == 4


@pytest.mark.xdist_group("derive")
def test_a_corrupted_form_is_caught(monkeypatch):
    from sasaki.derive import min_command
    from sasaki.derive.pipeline import derive

    # a wrong binomial coefficient in one Leibniz rule (i = 1 terms doubled)
    monkeypatch.setattr(min_command, "comb", lambda j, i: (2 if i == 1 else 1) * __import__(
        "math").comb(j, i))
    with pytest.raises(AssertionError, match="differs from the engine"):
        min_command.verify(derive, ("identity",), points=1)


@pytest.mark.xdist_group("derive")
def test_natural_condition_from_the_boundary_terms():
    from sasaki.derive import equations

    lines = equations.min_command_boundary_conditions()
    assert any("M = 0" in s for s in lines)
    from sasaki.derive.functionals import command_velocity

    def wrong(s):  # J^2 in place of J^3: b_2 is J^3 times the command velocity
        return s.inertia.J * s.inertia.J * command_velocity(s)

    with pytest.raises(AssertionError, match="b_2"):
        equations._boundary_b2("min_command", wrong, 6)


# ---------------------------------------------------------------------------
# The identities of the plant along generated trajectories
# ---------------------------------------------------------------------------
def test_plant_identities_along_a_trajectory(rng):
    sysm = H.system("min_command")
    J = np.array(PAPER["J"], float)
    C, K = ACT["C"], ACT["K"]
    y0 = np.zeros(sysm.n)
    y0[:9] = so3.exp(rng.normal(size=3)).ravel()
    y0[9:] = 0.5 * rng.normal(size=sysm.n - 9)
    h, n = 1e-4, 2000
    Y = sysm.integrate_fixed(y0, 0.0, h, n, "rk8", J=J, C=C)
    W0, W1, W2 = (Y[:, 9 + 3 * k: 12 + 3 * k] for k in range(3))
    tau = torque(J, W1)
    M = command(J, C, K, W0, W1, W2)

    def ddt(X):  # 4th-order central differences, error ~ h^4 |X^(5)| / 30
        return (X[:-4] - 8 * X[1:-3] + 8 * X[3:-1] - X[4:]) / (12 * h)

    Om, Omd, taud = W0[2:-2], ddt(W0), ddt(tau)
    Jinv = np.linalg.inv(J)
    scale = np.abs(tau).max() + np.abs(taud).max()
    # J Omegadot = J Omega x Omega + tau
    assert np.abs(Omd @ J.T - np.cross(Om @ J.T, Om) - tau[2:-2]).max() < 1e-8 * scale
    # C taudot + tau = K M
    assert np.abs(C * taud + tau[2:-2] - K * M[2:-2]).max() < 1e-8 * scale
    # u = J^-1 taudot + nabla_Omega (J^-1 tau) = W2
    u = taud @ Jinv.T + H.nabla(J, Jinv, Om, tau[2:-2] @ Jinv.T)
    assert np.abs(u - W2[2:-2]).max() < 1e-8 * (np.abs(W2).max() + 1.0)


def test_command_matches_connection_matrix(rng):
    """so3.nabla (the connection the command uses) and so3.nabla_matrix agree."""
    for _ in range(5):
        A = rng.normal(size=(3, 3))
        J = A @ A.T + np.eye(3)
        a, b = rng.normal(size=3), rng.normal(size=3)
        assert np.allclose(so3.nabla_matrix(J, a) @ b, so3.nabla(J, a, b),
                           rtol=1e-13, atol=1e-13)
        assert np.allclose(so3.nabla_matrix(J, a) @ a, -np.linalg.solve(J, np.cross(J @ a, a)),
                           rtol=1e-12, atol=1e-13)


# ---------------------------------------------------------------------------
# Boundary-value problems
# ---------------------------------------------------------------------------
def _M(sol, t):
    Y = sol(t)
    return command(sol.params["J"], sol.params["C"], sol.data["K"],
                   *(Y[..., 9 + 3 * k: 12 + 3 * k] for k in range(3)))


def test_paper_solutions_meet_their_conditions(paper_mc):
    J = np.array(PAPER["J"], float)
    for sol in paper_mc.values():
        assert sol.residual_history[-1] <= 1e-10
        assert so3.distance(sol.R(sol.T), PAPER["RT"]) < 1e-9
        assert np.abs(sol(sol.T)[9:12] - PAPER["OmegaT"]).max() < 1e-9
    free, clamped = paper_mc["min_command"], paper_mc["min_command_clamped"]
    Mmax = np.abs(_M(free, np.linspace(0, free.T, 201))).max()
    # the natural condition of a free torque: no command at the ends
    assert np.abs(_M(free, np.array([0.0, free.T]))).max() < 1e-9 * Mmax
    # clamped at rest: tau = J W1 = 0 at both ends
    assert np.abs(torque(J, clamped(np.array([0.0, clamped.T]))[:, 12:15])).max() < 1e-10
    assert free.cost < clamped.cost


@pytest.mark.parametrize("name", ["min_command", "min_command_clamped"])
def test_cost_matches_independent_functional(name, paper_mc):
    sol = paper_mc[name]
    dens = H.command_density(ACT["C"], ACT["K"])
    indep = H.functional_along(H.sol_eval(sol), sol.T, H.PAPER_J, dens)
    assert abs(sol.cost - indep) < 1e-9 * indep


@pytest.mark.parametrize("name", ["min_command", "min_command_clamped"])
def test_stationarity_and_minimality(name, paper_mc):
    sol = paper_mc[name]
    T, f = sol.T, H.sol_eval(sol)
    dens = H.command_density(ACT["C"], ACT["K"])
    # free torque: variations with eta = eta' = 0 at the ends but eta'' free (this checks
    # the natural condition); clamped: eta'' = 0 there too
    power = 2 if name == "min_command" else 3
    base = H.functional_along(f, T, H.PAPER_J, dens)
    hh = 1e-3
    for c in ([1.0, 0.0, 0.0], [0.2, 0.7, -0.4], [-0.5, 0.1, 0.9]):
        eta = H.bump(T, c, power)

        def G(s, eta=eta):
            return H.functional_along(f, T, H.PAPER_J, dens, eta, s)

        dG = (8 * (G(hh) - G(-hh)) - (G(2 * hh) - G(-2 * hh))) / (12 * hh)
        second = (G(0.05) - 2 * base + G(-0.05)) / 0.05**2
        assert abs(dG) <= 1e-6 * second, (c, dG, second)
        assert G(0.05) > base and G(-0.05) > base


def _ff_cost(sol, C, K):
    dens = H.command_density(C, K)
    return H.functional_along(H.sol_eval(sol), sol.T, np.asarray(sol.params["J"]), dens)


def test_lower_bound_on_the_paper_data(paper_mc):
    """The minimum is below the feed-forward cost of every nominal with the same end
    data and a free torque: the natural quintic in tension and the cubic."""
    free = paper_mc["min_command"]
    quintic = solve_bvp("natural_quintic_tension", **PAPER, **H.PAPER_EPS,
                        system=H.system("quintic_tension"))
    cubic = solve_bvp("cubic", **PAPER, system=H.system("cubic"))
    q, c = _ff_cost(quintic, **ACT), _ff_cost(cubic, **ACT)
    assert free.cost < q < c
    for nominal, ff in ((quintic, q), (cubic, c)):
        assert solve("min_command", **PAPER, **ACT, initial=nominal).cost < ff


# battery problems of seed 2024 with the paper's inertia (half of the distribution); with
# eigenvalue ratios above ~7 the J^3 weight of |M|_J^2 makes the optimum stiff, and
# min_command does not solve within the time limit (README, "Minimum command")
@pytest.mark.parametrize("index", [1, 6, 8])
def test_lower_bound_on_battery_problems(index):
    d, _ = battery.problem(2024, index, "cubic")
    assert np.allclose(d["J"], PAPER["J"])
    nq = solve_bvp("natural_quintic_tension", **d, **H.PAPER_EPS,
                   system=H.system("quintic_tension"))
    cu = solve_bvp("cubic", **d, system=H.system("cubic"))
    # Newton finds stationary curves, not only minima: the bound is the lowest found
    # from several starts (from the cubic alone, index 6 lands 0.4 % above the cubic)
    found = []
    for start, kw in ((None, {}), (None, {"segments": 1}), (nq, {}), (cu, {})):
        try:
            mc = solve("min_command", **d, **ACT, initial=start, **kw)
        except Exception:  # noqa: BLE001 - another start may solve
            continue
        assert mc.residual_history[-1] <= 1e-10
        found.append(mc.cost)
    assert found
    for nominal in (nq, cu):
        assert min(found) <= _ff_cost(nominal, **ACT)


# ---------------------------------------------------------------------------
# The direct route
# ---------------------------------------------------------------------------
MANOEUVRES = {
    "paper": dict(PAPER),
    "rest_to_rest_90": dict(PAPER, RT=so3.exp(np.pi / 2 * np.array([1, 1, 0]) / np.sqrt(2)),
                            Omega0=np.zeros(3), OmegaT=np.zeros(3)),
    "anisotropic": dict(PAPER, J=np.array([[0.12, 0.01, 0.0], [0.01, 0.08, 0.005],
                                           [0.0, 0.005, 0.05]]), T=3.0),
    "fast_end": dict(PAPER, OmegaT=np.array([1.5, -1.0, 0.8]), T=2.5),
}


@pytest.mark.parametrize("case", sorted(MANOEUVRES))
@pytest.mark.parametrize("ends", ["free", "clamped"])
def test_agrees_with_the_direct_route(case, ends):
    pytest.importorskip("casadi")
    from sasaki.ocp import solve_min_command

    d = MANOEUVRES[case]
    name = "min_command" if ends == "free" else "min_command_clamped"
    sol = solve(name, **d, **ACT)
    J = np.asarray(d["J"], float)
    # from ours: the same local optimum (the paper's data have two)
    ocp = solve_min_command(d["T"], d["R0"], d["RT"], d["Omega0"], d["OmegaT"], d["J"],
                            ACT["C"], ACT["K"], ends=ends, guess=sol)
    assert abs(sol.cost - ocp.cost) <= 1e-6 * ocp.cost
    nodes = ocp.t[ocp.node_index]
    Y = sol(nodes)
    Rs = Y[:, :9].reshape(-1, 3, 3)
    err_R = max(so3.distance(a, b) for a, b in zip(Rs, ocp.R[ocp.node_index]))
    err_W = np.abs(Y[:, 9:12] - ocp.Omega[ocp.node_index]).max()
    err_tau = np.abs(torque(J, Y[:, 12:15]) - ocp.tau[ocp.node_index]).max()
    scale = max(1.0, np.abs(ocp.tau).max())
    assert err_R < 1e-5 and err_W < 1e-5 and err_tau < 1e-5 * scale


def test_the_paper_data_have_two_local_optima(paper_mc):
    """The short way (the default solve, and the direct route from its default guess:
    0.6178) and the long way through a rotation near pi (0.2572, from the flat guess on
    one segment); each route reaches the other's optimum when started from it."""
    pytest.importorskip("casadi")
    from sasaki.ocp import solve_min_command

    d = PAPER
    args = (d["T"], d["R0"], d["RT"], d["Omega0"], d["OmegaT"], d["J"], ACT["C"], ACT["K"])
    short_ocp = solve_min_command(*args, ends="free")
    assert abs(paper_mc["min_command"].cost - short_ocp.cost) <= 1e-6 * short_ocp.cost
    long = solve("min_command", **PAPER, **ACT, segments=1)
    assert long.cost < 0.5 * short_ocp.cost
    J = np.asarray(d["J"], float)
    long_ocp = solve_min_command(*args, ends="free", guess=long)
    assert abs(long.cost - long_ocp.cost) <= 1e-6 * long.cost
    Jinv = np.linalg.inv(J)

    def curve(t):  # the direct route's jets: W1 = J^-1 tau, W2 = J^-1 taudot + nabla W1
        R, Om, tau, M = short_ocp.evaluate(t)
        W1 = tau @ Jinv.T
        W2 = ((ACT["K"] * M - tau) / ACT["C"]) @ Jinv.T + H.nabla(J, Jinv, Om, W1)
        return np.hstack([R.reshape(-1, 9), Om, W1, W2])

    again = solve("min_command", **PAPER, **ACT, segments=1, continuation=False,
                  initial=curve)
    assert abs(again.cost - short_ocp.cost) <= 1e-6 * short_ocp.cost


# ---------------------------------------------------------------------------
# The studies (sasaki.optimum) and the closed loop (sasaki paper --with-optimum)
# ---------------------------------------------------------------------------
def test_every_optimum_is_below_its_nominal():
    from sasaki import optimum

    c = optimum.nominal_costs(PAPER_SCENARIO)
    assert c["min_command[natural_quintic_tension]"] < c["natural_quintic_tension"] < c["cubic"]
    assert c["min_command[cubic]"] < c["cubic"]
    assert c["min_command"] == min(v for k, v in c.items() if k.startswith("min_command["))


def test_open_loop_from_the_offset_start():
    pytest.importorskip("casadi")
    from sasaki import optimum

    free = optimum.open_loop_from_offset(PAPER_SCENARIO)
    assert abs(free["variational"] - free["direct"]) <= 1e-6 * free["direct"]
    sat = optimum.open_loop_from_offset(PAPER_SCENARIO, M_max=0.8 * free["max_M"])
    # a binding saturation costs more; it is only a reference for the closed loop
    assert sat["direct_saturated"] > free["direct"]


def test_tension_study_finds_no_better_than_the_optimum():
    from sasaki import optimum

    (row,) = optimum.tension_study(PAPER_SCENARIO, Cs=(0.75,), eps1_grid=(0.0, 0.01),
                                   eps2_grid=(0.1, 0.5, 2.0))
    # the optimum of the quintic's class, as nominal_costs finds it from the quintic
    ref = optimum.nominal_costs(PAPER_SCENARIO)["min_command[natural_quintic_tension]"]
    assert abs(row["optimum"] - ref) <= 1e-8 * ref
    assert 1.0 < row["ratio"] <= row["ratio_paper"]


def test_paper_with_optimum_tracks_the_optimum(tmp_path):
    import json

    from sasaki.cli import main

    out = tmp_path / "paper"
    assert main(["paper", "--with-optimum", "--out", str(out), "--quiet", "--no-plots"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert {"natural_quintic_tension", "cubic", "min_command"} <= set(summary)
    assert (out / "tracking_min_command.csv").exists()
    # the nominal is the optimum in the natural quintic's class (the direct route's 0.6178)
    from sasaki.bvp import load_solution

    files = sorted(out.glob("nominal_min_command*.npz"))
    assert files, sorted(p.name for p in out.iterdir())
    sol = load_solution(files[0])
    assert abs(sol.cost - 0.6178083383705) < 1e-9


@pytest.mark.parametrize("problem, change, match", [
    ("min_command", {"C": 0.0}, "C"),
    ("min_command", {"C": -1.0}, "C"),
    ("min_command", {"K": None}, "K"),
    ("min_command", {"K": float("nan")}, "K"),
    ("min_command", {"tau0": [0.0, 0.0, 0.0]}, "tau0"),
    ("min_command_mixed", {"tauT": [0.0, 0.0, 1.0]}, "tauT"),
    ("min_command_clamped", {"tau0": [0.0, 1.0]}, "tau0"),
    ("natural_quintic_tension", {"C": 0.75}, "C is a parameter of the min_command"),
    ("min_command", {"initial": 3.0}, "initial"),
])
def test_bad_input_is_refused_by_name(problem, change, match):
    kw = {**PAPER, **ACT, **change}
    if not problem.startswith("min_command"):
        kw.pop("K")
    with pytest.raises(ValueError, match=match):
        solve_bvp(problem, **kw)


def test_plan_saves_the_optimum(tmp_path):
    from sasaki.bvp import load_solution
    from sasaki.cli import main

    out = tmp_path / "mc.npz"
    assert main(["plan", "--nominal", "min_command", "--out", str(out), "--quiet"]) == 0
    sol = load_solution(out)
    assert sol.problem == "min_command" and sol.data["K"] == ACT["K"]
    assert sol.residual <= 1e-10


def test_optimum_command_writes_its_study(tmp_path, capsys, monkeypatch):
    """``sasaki optimum`` end to end, on a narrowed tension grid (the full one takes
    ~4 min; its figures are in the README)."""
    import json

    from sasaki import optimum
    from sasaki.cli import main

    monkeypatch.setattr(optimum, "STUDY_C", (0.5, 0.75))
    monkeypatch.setattr(optimum, "EPS1_GRID", (0.0,))
    monkeypatch.setattr(optimum, "EPS2_GRID", (0.1, 0.5))
    out = tmp_path / "opt"
    assert main(["optimum", "--out", str(out)]) == 0
    res = json.loads((out / "optimum.json").read_text())
    assert (out / "tension_ratio.png").exists()
    c = res["nominal_costs"]
    assert (c["min_command"] <= c["min_command[natural_quintic_tension]"]
            < c["natural_quintic_tension"] < c["cubic"])
    assert all(r["ratio"] >= 1.0 for r in res["tension_study"])
    assert "wrote" in capsys.readouterr().out
