"""What a tracking run hands back: the CSV's columns (the plant's state among them) and
the typed errors of :func:`sasaki.tracking.simulate`."""
from __future__ import annotations

import math

import numpy as np
import pytest

from sasaki import experiment, so3
from sasaki import scenario as S
from sasaki.cli import main
from sasaki.errors import ConvergenceError, InputError, SasakiError

#: the paper's scenario on a coarser grid, the cubic alone (a run of a second)
QUICK = S.PAPER.with_(name="quick", samples=401, nominals=["cubic"])


@pytest.fixture(scope="module")
def cubic_csv(tmp_path_factory):
    out = tmp_path_factory.mktemp("quick")
    f = out / "quick.toml"
    f.write_text(S.to_toml(QUICK))
    assert main(["simulate", "--scenario", str(f), "--out", str(out / "run"), "--no-plots",
                 "--quiet"]) == 0
    path = out / "run" / "tracking_cubic.csv"
    header = path.read_text().splitlines()[0].split(",")
    return header, np.loadtxt(path, delimiter=",", skiprows=1)


def test_the_csv_has_the_plants_attitude_velocity_and_torque(cubic_csv):
    header, data = cubic_csv
    plant = [*(f"R{i}{j}" for i in range(3) for j in range(3)),
             "Omega_x", "Omega_y", "Omega_z", "tau_x", "tau_y", "tau_z"]
    assert header[-15:] == plant == list(experiment.PLANT_COLUMNS)
    assert header[:8] == ["t", "eR_J", "eOmega_J", "etau_J", "u_J", "M_J", "u_L2_J", "M_L2_J"]
    assert len(header) == len(set(header)) == data.shape[1]
    col = {name: data[:, k] for k, name in enumerate(header)}
    R = np.stack([col[f"R{i}{j}"] for i in range(3) for j in range(3)], axis=1).reshape(-1, 3, 3)
    Omega = np.stack([col[f"Omega_{a}"] for a in "xyz"], axis=1)
    tau = np.stack([col[f"tau_{a}"] for a in "xyz"], axis=1)
    # every row an attitude
    assert np.abs(np.einsum("kji,kjl->kil", R, R) - np.eye(3)).max() < 1e-12
    # the start the scenario sets: R(0) = R_d(0) exp(25 deg about y) with R_d(0) = I,
    # Omega(0) = R(0)^T Omega_d(0) + the offset, tau(0) = 0
    R0 = so3.exp(math.radians(25.0) * np.array([0.0, 1.0, 0.0]))
    assert np.abs(R[0] - R0).max() < 1e-14
    expected = R0.T @ np.array([0.8, -0.6, 0.4]) + np.array([0.3, -0.2, 0.1])
    assert np.abs(Omega[0] - expected).max() < 1e-14
    assert np.all(tau[0] == 0.0) and np.abs(tau).max() > 1e-3
    # R and Omega are one motion: dR/dt = R hat(Omega), by central differences
    dt = col["t"][1] - col["t"][0]
    dR = (R[2:] - R[:-2]) / (2 * dt)
    Rhat = np.einsum("kij,kjl->kil", R[1:-1], so3.hat(Omega[1:-1]))
    assert np.abs(dR - Rhat).max() < 1e-3 * np.abs(Rhat).max()


def test_simulate_raises_typed_input_errors():
    from sasaki.tracking import simulate

    with pytest.raises(InputError, match="unknown nominal 'septic'"):
        simulate(QUICK, "septic", np.zeros(3))
    with pytest.raises(InputError, match="y0_nominal"):
        simulate(QUICK, "cubic")
    with pytest.raises(InputError, match="y0_nominal must be a state"):
        simulate(QUICK, "cubic", np.zeros(4))


def test_a_chattering_command_is_a_convergence_error(monkeypatch):
    """More saturation switches than ``MAX_SWITCHES``: a :class:`ConvergenceError` (a
    ``RuntimeError`` and a ``SasakiError``), the CLI's failed computation."""
    import sasaki.tracking as tr

    sc = QUICK.with_(M_max=3.0)
    sol = experiment.plan(sc, "cubic", "auto")
    switches = tr.simulate(sc, "cubic", sol.y0).switches
    assert len(switches) >= 2  # the bound is met: the command enters and leaves it
    monkeypatch.setattr(tr, "MAX_SWITCHES", 1)
    with pytest.raises(ConvergenceError, match="more than 1 saturation switches") as e:
        tr.simulate(sc, "cubic", sol.y0)
    assert isinstance(e.value, SasakiError) and isinstance(e.value, RuntimeError)
