"""The CF4 integrator kernels: order, group structure, invariants, sensitivities.

Also the kernels' C sources (``templates/c/kernels/*.h``) compiled on their own,
around the hand-written toy system of ``tests/c/kernel_harness.c``, with every
warning an error.
"""
from __future__ import annotations

import ctypes
import os
import subprocess
from pathlib import Path

import _toy_systems as toys
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from sasaki.backends import build
from sasaki.dynamics import load_system
from sasaki.layouts import LAYOUTS, PARAMS
from sasaki.scenario import PAPER

HAVE_CC = build.have_compiler() and os.environ.get("SASAKI_BACKEND", "auto") != "numpy"
needs_cc = pytest.mark.skipif(not HAVE_CC, reason="no C compiler (or SASAKI_BACKEND=numpy)")
PAPER_J = PAPER.J
REPO = Path(__file__).resolve().parents[1]
KERNEL_DIR = REPO / "templates" / "c" / "kernels"
HARNESS = REPO / "tests" / "c" / "kernel_harness.c"
#: C99, every warning an error, optimised (some warnings need the optimiser's
#: data flow); never -ffast-math.
STRICT_CFLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2")


def _source(name):
    """``(directory, layout)``: the generated code (else the toy), without deriving it.

    Only the layout is needed here, so the sympy derivation that
    ``toys.source_for`` runs for the real systems is skipped.
    """
    if toys.generated_available(name):
        return None, tuple(LAYOUTS[name])
    if name in toys.TOY_NAMES:
        return toys.toy_directory(name), tuple(LAYOUTS[name])
    pytest.skip(toys.SKIP_REASON.format(name=name))


def _params(name, J, value=0.5):
    p = {"J": J}
    p.update({k: value for k, sh in PARAMS[name] if sh == ()})
    return p


def _y0(layout, rng, scale=1.0):
    parts = []
    for _, s in layout:
        if s == 9:
            parts.append(Rotation.from_rotvec(rng.normal(size=3)).as_matrix().ravel())
        else:
            parts.append(scale * rng.normal(size=s))
    return np.concatenate(parts)


def _log(R):
    return Rotation.from_matrix(R).as_rotvec()


def _distance(a, b):
    """Group distance on R plus the max norm on the vector parts."""
    dR = np.linalg.norm(_log(a[:9].reshape(3, 3).T @ b[:9].reshape(3, 3)))
    return max(dR, np.abs(a[9:] - b[9:]).max())


@needs_cc
@pytest.mark.parametrize("name", ["cubic_tension", "quintic_tension"])
def test_cf4_order_four(name):
    directory, layout = _source(name)
    s = load_system(name, "c", directory)
    rng = np.random.default_rng(0)
    y0 = _y0(layout, rng, scale=0.8)
    p = _params(name, toys_random_spd(rng))
    T = 1.0
    steps = [10, 20, 40, 80, 160]
    finals = [s.integrate_fixed(y0, 0.0, T / m, m, **p)[-1] for m in steps]
    ref = s.integrate_fixed(y0, 0.0, T / 2560, 2560, **p)[-1]
    errs = np.array([_distance(f, ref) for f in finals])
    orders = np.log2(errs[:-1] / errs[1:])
    assert np.all(np.abs(orders - 4.0) <= 0.3), (errs, orders)


def toys_random_spd(rng):
    A = rng.normal(size=(3, 3))
    J = A @ A.T + 0.5 * np.eye(3)
    return J / np.trace(J)


@needs_cc
def test_rotation_stays_orthogonal_over_1e5_steps():
    # the free rigid body (W1 = W2 = 0) stays bounded over long times; it
    # spins about 2 rad/s, so R sweeps the whole group many times
    directory, layout = _source("cubic_tension")
    s = load_system("cubic_tension", "c", directory)
    y0 = np.zeros(s.n)
    y0[:9] = np.eye(3).ravel()
    y0[9:12] = [1.2, -0.9, 1.3]
    states = s.integrate_fixed(y0, 0.0, 1e-3, 100_000, J=PAPER_J, eps=0.3)
    Rs = states[::1000, :9].reshape(-1, 3, 3)
    err = np.abs(np.einsum("kji,kjl->kil", Rs, Rs) - np.eye(3)).max()
    assert err <= 1e-13, err
    assert np.all(np.isfinite(states))


@needs_cc
@pytest.mark.parametrize("Jkind", ["paper", "spd", "identity"])
def test_geodesic_flow_conserves_rigid_body_invariants(Jkind):
    """cubic_tension with W1 = W2 = 0 is the free rigid body J W0' = J W0 x W0."""
    directory, layout = _source("cubic_tension")
    s = load_system("cubic_tension", "c", directory)
    rng = np.random.default_rng(2)
    J = {"paper": PAPER_J, "spd": toys_random_spd(rng), "identity": np.eye(3)}[Jkind]
    y0 = np.zeros(s.n)
    y0[:9] = Rotation.from_rotvec([0.3, -1.0, 2.0]).as_matrix().ravel()
    y0[9:12] = [1.0, -0.7, 0.4]
    drifts = []
    for h in (0.01, 0.005):
        m = int(round(20.0 / h))
        st = s.integrate_fixed(y0, 0.0, h, m, J=J, eps=0.7)
        assert np.all(st[:, 12:] == 0.0)  # W1, W2 stay exactly zero
        W = st[:, 9:12]
        R = st[:, :9].reshape(-1, 3, 3)
        energy = 0.5 * np.einsum("ki,ij,kj->k", W, J, W)
        momentum = np.einsum("kij,jl,kl->ki", R, J, W)
        de = np.abs(energy - energy[0]).max() / energy[0]
        dm = np.abs(momentum - momentum[0]).max() / np.linalg.norm(momentum[0])
        drifts.append(max(de, dm))
    assert drifts[1] <= 1e-6, drifts
    # integration accuracy: the drift shrinks like h^4 (or is at round-off)
    assert drifts[1] <= max(drifts[0] / 10.0, 1e-13), drifts


@needs_cc
@pytest.mark.parametrize("name", ["cubic_tension", "quintic_tension"])
def test_sensitivities_match_finite_differences(name):
    directory, layout = _source(name)
    s = load_system(name, "c", directory)
    rng = np.random.default_rng(3)
    y0 = _y0(layout, rng, scale=0.7)
    p = _params(name, toys_random_spd(rng), 0.3)
    h, m = 0.01, 150
    states, stm = s.integrate_fixed_sens(y0, 0.0, h, m, **p)
    np.testing.assert_array_equal(states, s.integrate_fixed(y0, 0.0, h, m, **p))
    nt = s.n_triv
    assert stm.shape == (nt, nt)
    yN = states[-1]
    RN = yN[:9].reshape(3, 3)

    def perturbed_final(vec, d):
        y = y0.copy()
        y[:9] = (y0[:9].reshape(3, 3) @ Rotation.from_rotvec(d * vec[:3]).as_matrix()).ravel()
        y[9:] += d * vec[3:]
        f = s.integrate_fixed(y, 0.0, h, m, **p)[-1]
        return np.concatenate([_log(RN.T @ f[:9].reshape(3, 3)), f[9:] - yN[9:]])

    fd = np.empty((nt, nt))
    d = 1e-5
    for j in range(nt):
        e = np.zeros(nt)
        e[j] = 1.0
        fd[:, j] = (perturbed_final(e, d) - perturbed_final(e, -d)) / (2 * d)
    scale = np.abs(stm).max()
    assert np.abs(stm - fd).max() <= 1e-6 * scale, np.abs(stm - fd).max() / scale
    # all_stm: one matrix per step, the last equals stm, the first is I
    _, stms = s.integrate_fixed_sens(y0, 0.0, h, m, all_stm=True, **p)
    assert stms.shape == (m + 1, nt, nt)
    np.testing.assert_array_equal(stms[-1], stm)
    np.testing.assert_array_equal(stms[0], np.eye(nt))


@needs_cc
@pytest.mark.parametrize("name", ["cubic_tension", "quintic_tension"])
def test_c_kernel_matches_numpy_reference(name):
    """The C kernel and the independent numpy CF4 (sasaki.backends.cf4) agree."""
    directory, layout = _source(name)
    c = load_system(name, "c", directory)
    n = load_system(name, "numpy", directory)
    rng = np.random.default_rng(4)
    y0 = _y0(layout, rng)
    p = _params(name, toys_random_spd(rng), 0.4)
    sc, mc = c.integrate_fixed_sens(y0, 0.0, 0.02, 25, **p)
    sn, mn = n.integrate_fixed_sens(y0, 0.0, 0.02, 25, **p)
    np.testing.assert_allclose(sc, sn, rtol=0, atol=1e-12 * np.abs(sn).max())
    np.testing.assert_allclose(mc, mn, rtol=0, atol=1e-11 * np.abs(mn).max())


@pytest.mark.numpy_only
def test_numpy_fallback_integrates():
    directory, layout = _source("cubic_tension")
    s = load_system("cubic_tension", "numpy", directory)
    rng = np.random.default_rng(5)
    y0 = _y0(layout, rng)
    st = s.integrate_fixed(y0, 0.0, 0.05, 20, J=PAPER_J, eps=0.2)
    assert st.shape == (21, s.n)
    R = st[-1, :9].reshape(3, 3)
    assert np.abs(R.T @ R - np.eye(3)).max() < 1e-14
    st2, stm = s.integrate_fixed_sens(y0, 0.0, 0.05, 20, J=PAPER_J, eps=0.2)
    np.testing.assert_array_equal(st, st2)
    assert stm.shape == (s.n_triv, s.n_triv)


@pytest.mark.parametrize(
    "name, backend",
    [
        ("sasaki_tso3", "c"),
        ("sasaki_t2so3", "numpy"),
        # its C source takes ~90 s to compile (test_backends.SLOW_COMPILE)
        pytest.param("sasaki_t2so3", "c", marks=pytest.mark.slow),
    ],
)
def test_sasaki_energy_conserved(name, backend):
    """Geodesics of the Sasaki metric conserve <<Gamma', Gamma'>> = sum_v |v|_J^2.

    With a full SPD J: the velocity fields Omega, Lambda (= K_1), Upsilon
    (= K_2) are orthogonal components of Gamma' (paper, eq. Weighted_Sasaki_T2).
    """
    if not toys.generated_available(name):
        pytest.skip(toys.SKIP_REASON.format(name=name))
    if backend == "c" and not HAVE_CC:
        pytest.skip("no C compiler")
    s = load_system(name, backend)
    rng = np.random.default_rng(6)
    y0 = _y0(s.layout, rng, scale=0.5)
    A = rng.standard_normal((3, 3))
    J = A @ A.T + 0.5 * np.eye(3)
    starts = np.cumsum([0] + [k for _, k in s.layout])
    sl = {f: slice(a, a + k) for (f, k), a in zip(s.layout, starts)}
    vel = ["Omega", "Lambda"] + (["Upsilon"] if name == "sasaki_t2so3" else [])

    def drift(h):
        st = s.integrate_fixed(y0, 0.0, h, int(round(4.0 / h)), **_params(name, J))
        energy = sum(np.einsum("ki,ij,kj->k", st[:, sl[v]], J, st[:, sl[v]]) for v in vel)
        return np.abs(energy - energy[0]).max() / energy[0]

    # "to integration accuracy": the drift is small and falls like h^4
    # (ratio >= 12 on halving, i.e. observed order >= 3.6) until round-off.
    d1, d2 = drift(0.004), drift(0.002)
    assert d2 <= 1e-8
    assert d2 <= d1 / 12 or d2 <= 1e-12, (d1, d2)


def _kernel_constants(folder: Path) -> Path:
    """``folder``, holding the harness's ``kernel_constants.h``: the block a generated
    source holds ahead of the kernels."""
    from sasaki.derive.codegen import kernel_constants

    (folder / "kernel_constants.h").write_text(kernel_constants.render())
    return folder


def _strict_compile(source: Path, out: Path, *extra: str) -> None:
    cmd = [*build.compiler(), *STRICT_CFLAGS, *extra, "-c", str(source), "-o", str(out)]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0 and r.stderr == "", f"{' '.join(cmd)}\n{r.stderr}"


@needs_cc
@pytest.mark.parametrize("level, header", [(1, "cf4.h"), (2, "rkmk.h"), (3, "shoot.h")])
def test_kernel_header_compiles_standalone(level, header, tmp_path):
    """Each kernel, after the ones it builds on, is warning-free C99 on its own."""
    assert (KERNEL_DIR / header).is_file()
    _strict_compile(HARNESS, tmp_path / "harness.o", f"-DTOY_KERNELS={level}", f"-I{KERNEL_DIR}",
                    f"-I{_kernel_constants(tmp_path)}")


@needs_cc
def test_generated_source_compiles_with_every_warning_an_error(tmp_path):
    source = toys.generated_dir() / "c_cubic.c"
    if not source.is_file():
        source = toys.toy_directory("cubic") / "c_cubic.c"
    _strict_compile(source, tmp_path / "c_cubic.o")
    # a closed loop: the switch-located CF4 (kernels/located.h) is only in systems with outputs
    loop = toys.generated_dir() / "c_tracking_cubic.c"
    if loop.is_file():
        _strict_compile(loop, tmp_path / "c_tracking_cubic.o")


@needs_cc
@pytest.mark.parametrize("name", ["cubic", "tracking_cubic"])
def test_generated_header_declares_what_its_source_defines(name, tmp_path):
    """c_<name>.h then c_<name>.c in one translation unit: a declaration that differs
    from its definition (a run-limit argument missing) is an error."""
    folder = toys.generated_dir()
    if not (folder / f"c_{name}.c").is_file():
        pytest.skip("generated/ not present")
    unit = tmp_path / "unit.c"
    unit.write_text(f'#include "{folder / f"c_{name}.h"}"\n#include "{folder / f"c_{name}.c"}"\n')
    _strict_compile(unit, tmp_path / "unit.o")


@needs_cc
def test_kernel_headers_integrate_the_toy_exactly():
    """The standalone kernels on the harness's toy Rdot = R hat(w), wdot = -c w.

    With c = 0 both schemes are exact on R (constant w: each step multiplies
    by exp(h hat(w)); RKMK's increments are parallel to w, where
    J_r^{-1}(u) w = w).  With c > 0 the vector part is the linear test
    equation, so w_n = w_0 p(-c h)^n with the stability polynomial of the
    vector scheme (CF4: classical RK4; the harness's RKMK tableau: Heun), and
    the w-block of the state-transition matrix is p(-c h)^n I.
    """
    # the kernels inlined, so that the build cache's key (the source text) covers them
    from sasaki.derive.codegen import kernel_constants

    source = HARNESS.read_text().replace('#include "kernel_constants.h"',
                                         kernel_constants.render())
    for header in ("so3.h", "group_so3.h", "cf4.h", "rkmk.h", "shoot.h"):
        source = source.replace(f'#include "{header}"', (KERNEL_DIR / header).read_text())
    lib = ctypes.CDLL(str(build.build_shared(source, "kernel_harness")))
    dbl = np.ctypeslib.ndpointer(np.float64, flags="C_CONTIGUOUS")
    ints = np.ctypeslib.ndpointer(np.int32, flags="C_CONTIGUOUS")
    lib.toy_cf4.argtypes = [dbl, ctypes.c_double, ctypes.c_long, dbl, dbl, dbl, ctypes.c_void_p]
    lib.toy_rk.argtypes = [dbl, ctypes.c_double, ctypes.c_long, dbl, ctypes.c_int, ints, dbl, dbl]
    w0 = np.array([0.7, -1.1, 0.4])
    y0 = np.concatenate([np.eye(3).ravel(), w0])
    n, h = 50, 0.02
    R_exact = Rotation.from_rotvec(n * h * w0).as_matrix().ravel()
    cols = np.arange(6, dtype=np.int32)
    polys = {"cf4": lambda z: 1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24,
             "rk": lambda z: 1 + z + z**2 / 2}
    for c in (0.0, 0.8):
        P = np.array([c])
        for scheme, p in polys.items():
            states, stm = np.empty((n + 1, 12)), np.empty((6, 6))
            if scheme == "cf4":
                rc = lib.toy_cf4(y0, h, n, P, states, stm, None)
            else:
                rc = lib.toy_rk(y0, h, n, P, 6, cols, states, stm)
            assert rc == 0
            g = p(-c * h) ** n
            # round-off of 50 steps of O(1) entries
            assert np.abs(states[-1, 9:] - g * w0).max() <= 1e-14, (scheme, c)
            assert np.abs(stm[3:, 3:] - g * np.eye(3)).max() <= 1e-14, (scheme, c)
            if c == 0.0:
                assert np.abs(states[-1, :9] - R_exact).max() <= 1e-13, scheme
