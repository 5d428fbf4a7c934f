"""Every backend against a reference evaluation of the sympy expressions, plus the loader.

Runs against the real generated code when ``generated/numpy_<name>.py``
exists, else against toys rendered into a temporary directory
(``tests/_toy_systems.py``), else skips with the reason.

The reference (:func:`dag_reference`) evaluates the FirstOrderSystem's
expressions node by node with numpy, each distinct subexpression once: the
systems' expressions are DAGs with heavy sharing (``sasaki_t2so3`` has under
2000 distinct nodes but prints to millions of characters), so this takes
milliseconds where ``sympy.lambdify`` of the printed tree takes minutes.  It
shares nothing with the code generators (no CSE, no printers, no templates).
``test_dag_reference_matches_lambdify`` checks it against ``sympy.lambdify``
(pydy-style) in the default suite; the ``slow`` test
``test_every_backend_matches_lambdify_exhaustive`` runs the original
lambdify comparison on every system.

Only the reference tests need the derivation (``sasaki.derive.pipeline``,
about a minute of sympy): every other test reads the layout from
:mod:`sasaki.layouts` (:func:`_runtime_source`), so the ``numpy_only`` pass
of ``make test`` exercises the runtime without rebuilding any sympy.
"""
from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import _toy_systems as toys
import numpy as np
import pytest

from sasaki.backends import build
from sasaki.dynamics import load_system
from sasaki.layouts import GROUP_OF, LAYOUTS, PARAMS, ROTATIONS, SYSTEM_NAMES, VARIATIONAL_SYSTEMS
from sasaki.scenario import PAPER

HAVE_CC = build.have_compiler() and os.environ.get("SASAKI_BACKEND", "auto") != "numpy"
needs_cc = pytest.mark.skipif(not HAVE_CC, reason="no C compiler (or SASAKI_BACKEND=numpy)")
#: Systems whose generated C takes minutes to compile at -O2 (sasaki_t2so3: a
#: 575 kB source, ~90 s of gcc): the default suite checks their numpy backend,
#: the ``slow`` tests their C backend too.
SLOW_COMPILE = ("sasaki_t2so3",)
PAPER_J = PAPER.J
REPO = Path(__file__).resolve().parent.parent


def _source(name):
    """``(directory, FirstOrderSystem)``: derives the real system (sympy, slow)."""
    src = toys.source_for(name)
    if src is None:
        pytest.skip(toys.SKIP_REASON.format(name=name))
    return src


def _runtime_source(name):
    """``(directory, layout)`` of what :func:`_source` would test, without deriving."""
    if toys.generated_available(name):
        return None, tuple(LAYOUTS[name])
    if name in toys.TOY_NAMES:
        return toys.toy_directory(name), tuple(LAYOUTS[name])
    pytest.skip(toys.SKIP_REASON.format(name=name))


#: the systems on SO(3) (those on the other groups: tests/test_lie_integrate.py and
#: tests/test_lie_systems.py)
SO3_SYSTEMS = tuple(n for n in SYSTEM_NAMES if GROUP_OF[n] == "SO3")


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


def _free_params(system):
    """``(param name, flat index, symbol)`` of every parameter symbol not in the state."""
    import sympy as sp

    seen = set(system.state)
    out = []
    for p in system.params:
        for a, s in enumerate(p.symbols):
            if isinstance(s, sp.Symbol) and s not in seen:
                seen.add(s)
                out.append((p.name, a, s))
    return out


def lambdify_reference(system):
    """rhs(y, params) -> array, straight from the FirstOrderSystem's expressions
    (a system with intermediates, min_command: each lambdified and evaluated in
    order, :func:`sasaki.derive.first_order.numeric`)."""
    import sympy as sp

    if system.intermediates:
        from sasaki.derive.first_order import numeric

        f_num = numeric(system, list(system.rhs))
        return lambda y, params: np.array(f_num(y, params), dtype=float)
    pnames = _free_params(system)
    syms = list(system.state) + [s for _, _, s in pnames]
    f = sp.lambdify(syms, list(system.rhs), modules="math", cse=False)

    def rhs(y, params):
        vals = list(map(float, y))
        for pn, a, _ in pnames:
            vals.append(float(np.ravel(params[pn])[a]))
        return np.array(f(*vals), dtype=float)

    return rhs


def dag_reference(system):
    """rhs(Y, params) -> (count, n): the system's expressions evaluated node by node.

    Every distinct subexpression is evaluated once (memoised by sympy
    equality) on all states at once; only Add, Mul, integer Pow, rationals and
    symbols occur, anything else raises.
    """
    pnames = _free_params(system)

    def rhs(Y, params):
        Y = np.asarray(Y, dtype=float)
        memo = {s: Y[:, i] for i, s in enumerate(system.state)}
        for pn, a, s in pnames:
            memo[s] = float(np.ravel(params[pn])[a])
        pending = list(system.intermediates)  # defined in order, each before its use

        def ev(e):
            v = memo.get(e)
            if v is not None:
                return v
            if e.is_Add or e.is_Mul:
                args = [ev(t) for t in e.args]
                v = args[0]
                for t in args[1:]:
                    v = v + t if e.is_Add else v * t
            elif e.is_Pow and e.exp.is_Integer:
                v = ev(e.base) ** int(e.exp)
            elif e.is_Rational:
                v = float(e)
            else:
                raise TypeError(f"dag_reference: unsupported node {e.func.__name__}: {e}")
            memo[e] = v
            return v

        for sym, e in pending:
            memo[sym] = ev(e)
        out = np.empty_like(Y)
        for i, e in enumerate(system.rhs):
            out[:, i] = ev(e)
        return out

    return rhs


def _assert_close(a, b, what):
    scale = np.maximum(np.abs(b).max(axis=-1, keepdims=True), 1e-300)
    err = np.abs(a - b) / scale
    assert err.max() <= 1e-12, f"{what}: max relative error {err.max():.3g}"


def _has_symbolic_J(system):
    return any(not hasattr(s, "is_number") or not s.is_number for s in system.params[0].symbols)


def _check_backends_against(name, reference, with_c=True):
    """numpy, C (if a compiler runs) and ``reference`` agree to rtol 1e-12 on >= 100 states."""
    directory, system = _source(name)
    rng = np.random.default_rng(12345)
    backends = [load_system(name, "numpy", directory)]
    if HAVE_CC and with_c:
        backends.append(load_system(name, "c", directory))
    ref = reference(system)
    Y = random_states(system.layout, rng)
    for label, params in param_sets(name, rng):
        # general symmetric J only when the system is built with a symbolic J
        if label != "identity" and not _has_symbolic_J(system):
            continue
        expect = ref(Y, params)
        for b in backends:
            batch = b.rhs(Y, **params)
            _assert_close(batch, expect, f"{name} {b.backend} batch, J={label}")
            single = np.array([b.rhs(y, **params) for y in Y[:10]])
            _assert_close(single, expect[:10], f"{name} {b.backend} single, J={label}")
        if len(backends) == 2:
            ja, jb = (b.jacobian(Y[:20], **params) for b in backends)
            np.testing.assert_allclose(ja, jb, rtol=1e-12, atol=1e-12 * np.abs(jb).max())


def _lambdify_batch(system):
    ref = lambdify_reference(system)
    return lambda Y, params: np.array([ref(y, params) for y in Y])


@pytest.mark.xdist_group("derive")  # the derivation caches
@pytest.mark.parametrize("name", VARIATIONAL_SYSTEMS)
def test_every_backend_matches_reference(name):
    """numpy, C (if a compiler runs; not for SLOW_COMPILE) and :func:`dag_reference`
    agree to rtol 1e-12.  (The tracking systems, whose expressions read ordered
    intermediates and a Piecewise, are checked the same way in
    ``test_tracking_codegen.py``.)"""
    _check_backends_against(name, dag_reference, with_c=name not in SLOW_COMPILE)


@needs_cc
@pytest.mark.slow
@pytest.mark.xdist_group("derive")  # the derivation caches
@pytest.mark.parametrize("name", SLOW_COMPILE)
def test_slow_compile_c_backend_matches_reference(name):
    """The C backend of the SLOW_COMPILE systems against :func:`dag_reference`."""
    _check_backends_against(name, dag_reference)


@pytest.mark.xdist_group("derive")  # the derivation caches
@pytest.mark.slow
@pytest.mark.parametrize("name", VARIATIONAL_SYSTEMS)
def test_every_backend_matches_lambdify_exhaustive(name):
    """The same against ``sympy.lambdify`` of every system (minutes for sasaki_t2so3)."""
    _check_backends_against(name, _lambdify_batch)


@pytest.mark.xdist_group("derive")  # the derivation caches
@pytest.mark.parametrize("name", ["cubic_tension", "quintic"])
def test_dag_reference_matches_lambdify(name):
    """The DAG evaluator equals sympy.lambdify, and both see a one-coefficient change."""
    import sympy as sp

    _, system = _source(name)
    rng = np.random.default_rng(99)
    Y = random_states(system.layout, rng, count=40)
    dag, lam = dag_reference(system), _lambdify_batch(system)
    for _, params in param_sets(name, rng):
        _assert_close(dag(Y, params), lam(Y, params), f"{name} dag vs lambdify")
    # a corrupted system (one rhs row perturbed) is told apart by the reference
    k = system.n - 1
    bad = system.rhs[:k] + (system.rhs[k] * sp.Rational(1000001, 1000000),)
    corrupt = dataclasses.replace(system, rhs=bad)
    params = param_sets(name, rng)[-1][1]
    err = np.abs(dag_reference(corrupt)(Y, params) - dag(Y, params)).max()
    assert err > 1e-9 * np.abs(dag(Y, params)).max()


@pytest.mark.numpy_only
@pytest.mark.parametrize("name", SO3_SYSTEMS)
def test_runtime_backends_evaluate_every_system(name):
    """Every generated system loads and evaluates on the default backend (numpy in the
    ``numpy_only`` pass, with no compiler): batch = single = ``out=``, finite, and the
    rotation rows are ``R hat(omega)``.  Needs no sympy (values: the reference tests)."""
    directory, layout = _runtime_source(name)
    # the default backend, but no minutes-long compile in the default suite
    s = load_system(name, "numpy" if name in SLOW_COMPILE else "auto", directory=directory)
    if os.environ.get("SASAKI_BACKEND") == "numpy":
        assert s.backend == "numpy"
    rng = np.random.default_rng(12345)
    Y = random_states(layout, rng, count=24)
    for label, params in param_sets(name, rng):
        batch = s.rhs(Y, **params)
        assert batch.shape == Y.shape and np.all(np.isfinite(batch)), label
        for y, row in zip(Y[:5], batch[:5]):
            np.testing.assert_array_equal(s.rhs(y, **params), row)
        starts = dict(zip((f for f, _ in layout), np.cumsum([0] + [k for _, k in layout])))
        for rot, vel in ROTATIONS[name]:
            R = Y[:, starts[rot] : starts[rot] + 9].reshape(-1, 3, 3)
            om = Y[:, starts[vel] : starts[vel] + 3]
            Rdot = np.einsum("kij,kjl->kil", R, np.array([_hat(o) for o in om])).reshape(-1, 9)
            rows = batch[:, starts[rot] : starts[rot] + 9]
            _assert_close(rows, Rdot, f"{name} {rot} rows, J={label}")
        jac = s.jacobian(Y[:3], **params)
        assert jac.shape == (3, Y.shape[1], Y.shape[1]) and np.all(np.isfinite(jac))


@pytest.mark.numpy_only
@pytest.mark.parametrize("name", VARIATIONAL_SYSTEMS)  # tracking: test_tracking_codegen.py
def test_jacobian_matches_central_differences(name):
    directory, layout = _runtime_source(name)
    rng = np.random.default_rng(7)
    s = load_system(name, "numpy", directory)
    Y = random_states(layout, rng, count=8)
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
    directory, layout = _runtime_source(name)
    s = load_system(name, "numpy", directory)
    rng = np.random.default_rng(1)
    Y = random_states(layout, rng, count=6).reshape(2, 3, -1)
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
    directory, layout = _runtime_source(name)
    c = load_system(name, "c", directory)
    rng = np.random.default_rng(3)
    Y = random_states(layout, rng, count=7)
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
    directory, _ = _runtime_source("cubic_tension")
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
    directory, _ = _runtime_source("cubic_tension")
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
    directory, _ = _runtime_source("cubic_tension")
    d = "None" if directory is None else repr(str(directory))  # None: the generated package
    code = f"""
        import warnings
        warnings.simplefilter("always")
        from sasaki.dynamics import load_system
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
    directory, _ = _runtime_source("cubic_tension")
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


@pytest.mark.numpy_only
def test_numpy_runtime_needs_no_sympy_and_no_compiler(tmp_path):
    """Every generated system loads and integrates on the numpy backend in a process
    where ``import sympy`` fails and the compiler does not exist."""
    names = [n for n in SO3_SYSTEMS if toys.generated_available(n)]
    if not names:
        pytest.skip("no generated systems (run `make derive`)")
    code = f"""
        import sys
        sys.modules["sympy"] = None  # any import of sympy now fails
        import numpy as np
        from sasaki.layouts import PARAMS, slices
        from sasaki.scenario import PAPER
        from sasaki.dynamics import load_system
        for name in {names!r}:
            s = load_system(name, "numpy")
            y = 0.1 * np.arange(1, s.n + 1)
            for q in slices(name).values():
                if q.stop - q.start == 9:
                    y[q] = np.eye(3).ravel()
            p = {{"J": PAPER.J}}
            p.update({{k: 0.3 for k, sh in PARAMS[name] if sh == ()}})
            st = s.integrate_fixed(y, 0.0, 0.01, 5, **p)
            assert st.shape == (6, s.n) and np.all(np.isfinite(st)), name
        assert "sympy" not in [m.split(".")[0] for m in sys.modules if sys.modules[m]]
        print("OK")
    """
    env = {"CC": "/nonexistent/cc", "SASAKI_BACKEND": "numpy", "SASAKI_CACHE_DIR": str(tmp_path)}
    r = _run(code, env)
    assert r.returncode == 0 and "OK" in r.stdout, r.stdout + r.stderr


@needs_cc
@pytest.mark.skipif(not build.isa_flags(), reason="no instruction-set flags on this machine")
def test_isa_flags_change_no_bit_of_any_result(tmp_path, monkeypatch):
    """build.isa_flags (-mavx) changes the encoding only: the CF4 and RKMK8 steps, their
    sensitivities and a switch-located tracking run are bit for bit the baseline build's."""
    from sasaki import tracking
    from sasaki.backends import generated_dir, load_numpy_module
    from sasaki.backends.c_backend import load_c
    from sasaki.bvp import solve_bvp
    from sasaki.dynamics import System

    def systems(name: str) -> list[System]:
        out = []
        for isa, cache in ((None, None), ("", tmp_path / "baseline")):
            if isa is None:
                monkeypatch.delenv("SASAKI_ISA_FLAGS", raising=False)
            else:
                monkeypatch.setenv("SASAKI_ISA_FLAGS", isa)
                monkeypatch.setenv("SASAKI_CACHE_DIR", str(cache))
            clib = load_c(name, generated_dir() / f"c_{name}.c")
            out.append(System(name, "c", load_numpy_module(name), clib))
        assert out[0].clib.path != out[1].clib.path
        return out

    sol = solve_bvp("cubic", **PAPER.bvp_data("cubic"))
    runs = []
    for s in systems("cubic"):
        b = s.bind(J=PAPER.J)
        runs.append([b.integrate_fixed(sol.y0, 0.0, 1e-2, 300, method=m) for m in ("cf4", "rk8")]
                    + list(b.integrate_sens_cols(sol.y0, 0.0, 1e-2, 300, [0, 4, 11])))
    name = tracking.tracking_system(PAPER, "cubic")
    y0 = tracking.initial_state(PAPER, "cubic", sol.y0)
    for s in systems(name):
        b = s.bind(**tracking.tracking_params(PAPER, "cubic"))
        states, events, complete = b.integrate_located(y0, PAPER.T / PAPER.n_steps,
                                                       PAPER.n_steps, 1.2, 16)
        runs.append([states, np.array(events)])
        assert complete and events  # M_max = 1.2 saturates the paper's command
    for a, b in zip(runs[0] + runs[2], runs[1] + runs[3]):
        assert np.array_equal(a, b)
