"""Every backend against a sympy.lambdify reference (pydy-style), plus the loader.

Runs against the real generated code when ``generated/numpy_<name>.py``
exists, else against toys rendered into a temporary directory
(``tests/_toy_systems.py``), else skips with the reason.
"""
from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import _toy_systems as toys
import numpy as np
import pytest

from sasaki.backends import build
from sasaki.layouts import PARAMS, SYSTEM_NAMES
from sasaki.systems import load_system

HAVE_CC = build.have_compiler() and os.environ.get("SASAKI_BACKEND", "auto") != "numpy"
needs_cc = pytest.mark.skipif(not HAVE_CC, reason="no C compiler (or SASAKI_BACKEND=numpy)")
PAPER_J = np.diag([0.082, 0.0845, 0.1377])
REPO = Path(__file__).resolve().parent.parent


def _source(name):
    src = toys.source_for(name)
    if src is None:
        pytest.skip(toys.SKIP_REASON.format(name=name))
    return src


def _hat(a):
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def _expm(a):
    from scipy.spatial.transform import Rotation

    return Rotation.from_rotvec(a).as_matrix()


def random_spd(rng):
    A = rng.normal(size=(3, 3))
    return A @ A.T + 0.2 * np.eye(3)


def random_states(layout, rng, count=120):
    """States with random rotations, rotations near pi, and |W0| ~ 1e-8."""
    n = sum(s for _, s in layout)
    Y = np.empty((count, n))
    for k in range(count):
        parts = []
        for _, s in layout:
            if s == 9:
                u = rng.normal(size=3)
                u /= np.linalg.norm(u)
                kind = k % 4
                angles = (rng.uniform(0, np.pi), np.pi - 1e-7, np.pi, rng.uniform(0, 1e-6))
                angle = angles[kind]
                parts.append(_expm(angle * u).ravel())
            else:
                scale = 1e-8 if k % 5 == 0 else rng.uniform(0.1, 3.0)
                parts.append(scale * rng.normal(size=s))
        Y[k] = np.concatenate(parts)
    return Y


def param_sets(name, rng):
    scal = [p for p, sh in PARAMS[name] if sh == ()]
    out = []
    for label, J in (("identity", np.eye(3)), ("paper", PAPER_J), ("spd", random_spd(rng))):
        p = {"J": J, "Jinv": np.linalg.inv(J)}
        for s in scal:
            p[s] = float(rng.uniform(0.0, 1.5))
        out.append((label, p))
    return out


def lambdify_reference(system):
    """rhs(y, params) -> array, straight from the FirstOrderSystem's expressions."""
    import sympy as sp

    syms = list(system.state)
    pnames = []
    for p in system.params:
        for a, s in enumerate(p.symbols):
            if isinstance(s, sp.Symbol) and s not in syms:
                syms.append(s)
                pnames.append((p.name, a))
    f = sp.lambdify(syms, list(system.rhs), modules="math", cse=False)

    def rhs(y, params):
        vals = list(map(float, y))
        for pn, a in pnames:
            vals.append(float(np.ravel(params[pn])[a]))
        return np.array(f(*vals), dtype=float)

    return rhs


def _assert_close(a, b, what):
    scale = np.maximum(np.abs(b).max(axis=-1, keepdims=True), 1e-300)
    err = np.abs(a - b) / scale
    assert err.max() <= 1e-12, f"{what}: max relative error {err.max():.3g}"


@pytest.mark.numpy_only
@pytest.mark.parametrize("name", SYSTEM_NAMES)
def test_every_backend_matches_lambdify(name):
    """numpy, C (if a compiler runs) and lambdify agree to rtol 1e-12 on >= 100 states."""
    directory, system = _source(name)
    rng = np.random.default_rng(12345)
    backends = [load_system(name, "numpy", directory)]
    if HAVE_CC:
        backends.append(load_system(name, "c", directory))
    ref = lambdify_reference(system)
    Y = random_states(system.layout, rng)
    for label, params in param_sets(name, rng):
        # general symmetric J only when the system is built with a symbolic J
        if label != "identity" and not any(
            not hasattr(s, "is_number") or not s.is_number for s in system.params[0].symbols
        ):
            continue
        expect = np.array([ref(y, params) for y in Y])
        for b in backends:
            batch = b.rhs(Y, **params)
            _assert_close(batch, expect, f"{name} {b.backend} batch, J={label}")
            single = np.array([b.rhs(y, **params) for y in Y[:10]])
            _assert_close(single, expect[:10], f"{name} {b.backend} single, J={label}")
        if len(backends) == 2:
            ja, jb = (b.jacobian(Y[:20], **params) for b in backends)
            np.testing.assert_allclose(ja, jb, rtol=1e-12, atol=1e-12 * np.abs(jb).max())


@pytest.mark.numpy_only
@pytest.mark.parametrize("name", SYSTEM_NAMES)
def test_jacobian_matches_central_differences(name):
    directory, system = _source(name)
    rng = np.random.default_rng(7)
    s = load_system(name, "numpy", directory)
    Y = random_states(system.layout, rng, count=8)
    for label, params in param_sets(name, rng):
        b = s.bind(**params)
        for y in Y:
            Jan = b.jacobian(y)
            n = y.size
            fd = np.empty((n, n))
            for j in range(n):  # 4th-order central differences
                d = 1e-3 * max(1.0, abs(y[j]))
                e = np.zeros(n)
                e[j] = d
                fd[:, j] = (
                    -b.rhs(y + 2 * e) + 8 * b.rhs(y + e) - 8 * b.rhs(y - e) + b.rhs(y - 2 * e)
                ) / (12 * d)
            scale = max(np.abs(Jan).max(), 1.0)
            assert np.abs(Jan - fd).max() <= 1e-8 * scale, (label, np.abs(Jan - fd).max())


@pytest.mark.numpy_only
@pytest.mark.parametrize("name", ["cubic_tension"])
def test_shapes_and_out(name):
    directory, system = _source(name)
    s = load_system(name, "numpy", directory)
    rng = np.random.default_rng(1)
    Y = random_states(system.layout, rng, count=6).reshape(2, 3, -1)
    p = {"J": PAPER_J, "eps": 0.3}
    n = s.n
    assert s.rhs(Y, **p).shape == (2, 3, n)
    assert s.jacobian(Y, **p).shape == (2, 3, n, n)
    assert s.rhs(Y[0, 0], **p).shape == (n,)
    out = np.empty(n)
    r = s.rhs(Y[0, 0], out=out, **p)
    assert r is out
    np.testing.assert_array_equal(s.rhs(Y, **p)[1, 2], s.rhs(Y[1, 2], **p))
    assert s.layout == list(toys.LAYOUTS[name])
    assert s.params == [(a, tuple(b)) for a, b in PARAMS[name]]
    fast = s.bind(**p)
    np.testing.assert_array_equal(fast.rhs_into(Y[0, 0].copy(), np.empty(n)), s.rhs(Y[0, 0], **p))


@needs_cc
@pytest.mark.parametrize("name", ["cubic_tension", "quintic_tension"])
def test_c_fast_path_and_batch(name):
    directory, system = _source(name)
    c = load_system(name, "c", directory)
    rng = np.random.default_rng(3)
    Y = random_states(system.layout, rng, count=7)
    p = {"J": random_spd(rng)}
    p.update({k: 0.4 for k, sh in PARAMS[name] if sh == ()})
    fast = c.bind(**p)
    y, out = Y[0].copy(), np.empty(c.n)
    for _ in range(3):  # cached pointers stay valid
        fast.rhs_into(y, out)
    np.testing.assert_array_equal(out, c.rhs(Y[0], **p))
    y[:] = Y[1]
    fast.rhs_into(y, out)
    np.testing.assert_array_equal(out, c.rhs(Y[1], **p))
    np.testing.assert_array_equal(c.rhs(Y, **p)[4], c.rhs(Y[4], **p))
    np.testing.assert_array_equal(c.jacobian(Y, **p)[4], c.jacobian(Y[4], **p))


@pytest.mark.numpy_only
def test_parameter_validation():
    directory, _ = _source("cubic_tension")
    s = load_system("cubic_tension", "numpy", directory)
    y = random_states(s.layout, np.random.default_rng(0), count=1)[0]
    good = {"J": PAPER_J, "eps": 0.1}
    s.rhs(y, **good)
    s.rhs(y, J=PAPER_J, Jinv=np.linalg.inv(PAPER_J), eps=0.0)
    bad = [
        (dict(J=np.eye(2), eps=0.1), "shape"),
        (dict(J=PAPER_J + np.triu(np.ones((3, 3)), 1) * 0.01, eps=0.1), "symmetric"),
        (dict(J=-PAPER_J, eps=0.1), "positive definite"),
        (dict(J=PAPER_J, Jinv=np.eye(3), eps=0.1), "inverse"),
        (dict(J=PAPER_J, eps=-1.0), "eps"),
        (dict(J=PAPER_J, eps=float("nan")), "eps"),
    ]
    for kw, msg in bad:
        with pytest.raises(ValueError, match=msg):
            s.rhs(y, **kw)
    with pytest.raises(TypeError, match="eps1"):
        s.rhs(y, J=PAPER_J, eps=0.1, eps1=2.0)
    with pytest.raises(TypeError, match="eps"):
        s.rhs(y, J=PAPER_J)
    with pytest.raises(ValueError, match="unknown system"):
        load_system("nope")
    with pytest.raises(ValueError, match="backend"):
        load_system("cubic_tension", backend="fortran", directory=directory)
    R = y.copy()
    R[0] += 0.1
    with pytest.raises(ValueError, match="not a rotation"):
        s.integrate_fixed(R, 0.0, 0.1, 1, **good)


@pytest.mark.numpy_only
def test_backend_choice_env(monkeypatch):
    directory, _ = _source("cubic_tension")
    monkeypatch.setenv("SASAKI_BACKEND", "numpy")
    assert load_system("cubic_tension", directory=directory).backend == "numpy"
    monkeypatch.setenv("SASAKI_BACKEND", "bogus")
    with pytest.raises(ValueError, match="SASAKI_BACKEND"):
        load_system("cubic_tension", directory=directory)
    if HAVE_CC:
        monkeypatch.setenv("SASAKI_BACKEND", "c")
        assert load_system("cubic_tension", directory=directory).backend == "c"
        monkeypatch.delenv("SASAKI_BACKEND")
        assert load_system("cubic_tension", directory=directory).backend == "c"


def _run(code, env_extra, timeout=600):
    env = dict(os.environ)
    env.update(env_extra)
    env["PYTHONPATH"] = os.pathsep.join([str(REPO / "tests"), env.get("PYTHONPATH", "")])
    return subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        capture_output=True, text=True, env=env, timeout=timeout, cwd=str(REPO),
    )


@pytest.mark.numpy_only
def test_no_compiler_falls_back_with_exactly_one_warning(tmp_path):
    directory, _ = _source("cubic_tension")
    d = "None" if directory is None else repr(str(directory))  # None: the generated package
    code = f"""
        import warnings
        warnings.simplefilter("always")
        from sasaki.systems import load_system
        from sasaki.errors import CompilationError
        with warnings.catch_warnings(record=True) as w:
            warnings.simplefilter("always")
            a = load_system("cubic_tension", directory={d})
            b = load_system("cubic_tension", directory={d})
        assert a.backend == b.backend == "numpy", (a.backend, b.backend)
        msgs = [str(x.message) for x in w if "numpy backend" in str(x.message)]
        assert len(msgs) == 1, msgs
        try:
            load_system("cubic_tension", backend="c", directory={d})
        except CompilationError as e:
            assert e.command and "nonexistent" in e.command[0]
        else:
            raise SystemExit("backend='c' without a compiler did not raise")
        print("OK")
    """
    env = {"CC": "/nonexistent/cc", "SASAKI_BACKEND": "", "SASAKI_CACHE_DIR": str(tmp_path)}
    r = _run(code, env)
    assert r.returncode == 0 and "OK" in r.stdout, r.stdout + r.stderr


@needs_cc
def test_compilation_error_carries_command_and_stderr(tmp_path, monkeypatch):
    from sasaki.errors import CompilationError

    monkeypatch.setenv("SASAKI_CACHE_DIR", str(tmp_path))
    with pytest.raises(CompilationError) as ei:
        build.build_shared("int f(void) { return syntax error; }\n", "broken")
    assert "-O2" in ei.value.command and "error" in ei.value.stderr
    assert not list(tmp_path.glob("*.so")), "no partial library left behind"


@needs_cc
def test_stale_library_is_refused(tmp_path, monkeypatch):
    from sasaki.backends.c_backend import StaleLibraryError, load_library

    monkeypatch.setenv("SASAKI_CACHE_DIR", str(tmp_path))
    directory, _ = _source("cubic_tension")
    d = directory if directory is not None else toys.generated_dir()
    text = (Path(d) / "c_cubic_tension.c").read_text()
    lib = build.build_shared(text, "c_cubic_tension")
    load_library("cubic_tension", text, lib)  # current: fine
    # a newer generated source (different code, correct digest) must refuse the old library
    changed = text.replace("static int cf4_run", "/* changed */\nstatic int cf4_run")
    newer = build.embed_digest(changed)
    with pytest.raises(StaleLibraryError, match="rebuild"):
        load_library("cubic_tension", newer, lib)
    # a hand-edited source (digest no longer matches its text) is refused too
    edited = text.replace("static int cf4_run", "/* edited */\nstatic int cf4_run")
    with pytest.raises(StaleLibraryError, match="edited"):
        load_library("cubic_tension", edited, lib)


@needs_cc
def test_cache_concurrent_builds_compile_once(tmp_path):
    """Several processes building the same source at once: one compile, one library."""
    log = tmp_path / "cc.log"
    wrapper = tmp_path / "cc.sh"
    wrapper.write_text(f'#!/bin/sh\necho "$@" >> {log}\nexec cc "$@"\n')
    wrapper.chmod(0o755)
    cache = tmp_path / "cache"
    src = "double sasaki_probe(double x) { return 2.0 * x; }\n" + "/* pad */\n" * 100
    (tmp_path / "probe.c").write_text(src)
    code = f"""
        from sasaki.backends.build import build_shared
        print(build_shared(open({str(tmp_path / 'probe.c')!r}).read(), "probe"))
    """
    env = {"CC": str(wrapper), "SASAKI_CACHE_DIR": str(cache)}
    full = dict(os.environ, **env)
    procs = [
        subprocess.Popen([sys.executable, "-c", textwrap.dedent(code)], env=full,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=str(REPO))
        for _ in range(5)
    ]
    outs = [p.communicate(timeout=300) for p in procs]
    assert all(p.returncode == 0 for p in procs), outs
    paths = {o.strip() for o, _ in outs}
    assert len(paths) == 1, paths
    compiles = [line for line in log.read_text().splitlines() if "-shared" in line]
    assert len(compiles) == 1, compiles
    assert len(list(cache.glob("*.so"))) == 1
    assert not [p for p in cache.iterdir() if p.name.startswith(".")], "temporaries left"
