"""A damaged C build cache is detected before ``dlopen`` and repaired.

Every case compiles for real into a temporary ``SASAKI_CACHE_DIR`` (the user's
cache is never touched) through a wrapper compiler that logs each compile, then
damages the cached library and loads it in a fresh subprocess, so that a
SIGSEGV or SIGBUS fails the test instead of killing pytest.  A repaired load
must exit 0, give the same CF4 states as the numpy backend, print exactly one
line saying it rebuilt, and leave a library that matches its checksum record.
"""
from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from sasaki.backends import build, generated_dir

REPO = Path(__file__).resolve().parents[1]
NAME = "cubic"  # the cheapest generated system to compile (~1 s)
HAVE_CC = build.have_compiler() and os.environ.get("SASAKI_BACKEND", "auto") != "numpy"
pytestmark = [
    pytest.mark.skipif(not HAVE_CC, reason="no C compiler (or SASAKI_BACKEND=numpy)"),
    pytest.mark.skipif(
        not (generated_dir() / f"c_{NAME}.c").exists(), reason="no generated C (run `make derive`)"
    ),
]

#: Loads NAME on the C backend and checks it against the numpy backend.  The two
#: run the same CF4 scheme and differ only in the order of floating-point
#: operations, so over 5 steps of a state of size ~1 they agree to ~1e-15.
LOAD = f"""
    import numpy as np
    from sasaki.dynamics import load_system
    from sasaki.scenario import PAPER
    c, n = load_system({NAME!r}, "c"), load_system({NAME!r}, "numpy")
    assert c.backend == "c", c.backend
    y = 0.1 * np.arange(1, c.n + 1)
    y[:9] = np.eye(3).ravel()
    a = c.integrate_fixed(y, 0.0, 0.01, 5, J=PAPER.J)
    b = n.integrate_fixed(y, 0.0, 0.01, 5, J=PAPER.J)
    assert np.all(np.isfinite(a)) and np.max(np.abs(a - b)) < 1e-12, np.max(np.abs(a - b))
    print("OK")
"""


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


class Cache:
    """A private build cache and the compiler wrapper that logs into it."""

    def __init__(self, root: Path):
        self.root = root
        self.dir = root / "cache"
        self.log = root / "cc.log"
        self.env = dict(
            os.environ,
            CC=str(root / "cc.sh"),
            SASAKI_CACHE_DIR=str(self.dir),
            SASAKI_BACKEND="",
            PYTHONPATH=os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]),
        )

    def run(self, code: str = LOAD, *args: str) -> subprocess.CompletedProcess:
        return subprocess.run(
            [sys.executable, *args, "-c", textwrap.dedent(code)],
            capture_output=True, text=True, env=self.env, timeout=600, cwd=str(REPO),
        )

    def compiles(self) -> int:
        if not self.log.exists():
            return 0
        return sum("-shared" in line for line in self.log.read_text().splitlines())

    def library(self) -> Path:
        (lib,) = self.dir.glob(f"c_{NAME}-*.so")
        return lib

    def assert_repaired(self, r: subprocess.CompletedProcess, why: str) -> None:
        """``r`` loaded correctly after exactly one rebuild, saying ``why`` in one line."""
        assert r.returncode == 0 and "OK" in r.stdout, (r.returncode, r.stdout, r.stderr)
        lines = [line for line in r.stderr.splitlines() if line.strip()]
        assert len(lines) == 1 and "rebuilding" in lines[0] and why in lines[0], lines
        assert self.compiles() == 1
        lib = self.library()
        assert (lib.parent / (lib.name + ".sha256")).read_text().strip() == _sha(lib)
        assert not [p for p in self.dir.iterdir() if p.name.startswith(".")], "temporaries left"


@pytest.fixture(scope="module")
def pristine(tmp_path_factory) -> Cache:
    """A cache holding a freshly built library of NAME (built once per module)."""
    c = Cache(tmp_path_factory.mktemp("pristine"))
    wrapper = c.root / "cc.sh"
    wrapper.write_text('#!/bin/sh\necho "$@" >> "$SASAKI_TEST_CC_LOG"\nexec cc "$@"\n')
    wrapper.chmod(0o755)
    c.env["SASAKI_TEST_CC_LOG"] = str(c.log)
    r = c.run()
    assert r.returncode == 0 and "OK" in r.stdout and not r.stderr.strip(), r.stdout + r.stderr
    assert c.compiles() == 1
    return c


@pytest.fixture
def cache(pristine, tmp_path) -> Cache:
    """A private copy of the pristine cache (same compiler wrapper), compile log empty."""
    c = Cache(pristine.root)
    c.dir = tmp_path / "cache"
    c.log = tmp_path / "cc.log"
    shutil.copytree(pristine.dir, c.dir)
    c.env.update(SASAKI_CACHE_DIR=str(c.dir), SASAKI_TEST_CC_LOG=str(c.log))
    return c


def _foreign_library(where: Path) -> Path:
    """A valid shared library of something else (no symbol of NAME)."""
    src = where / "foreign.c"
    src.write_text("int sasaki_foreign(void) { return 42; }\n")
    out = where / "foreign.so"
    subprocess.run(["cc", "-shared", "-fPIC", "-o", str(out), str(src)], check=True)
    return out


def test_warm_load_neither_rebuilds_nor_warns(cache):
    r = cache.run()
    assert r.returncode == 0 and "OK" in r.stdout and not r.stderr.strip(), r.stderr
    assert cache.compiles() == 0


def test_empty_library_is_rebuilt(cache):
    cache.library().write_bytes(b"")
    cache.assert_repaired(cache.run(), "is empty")


def test_truncated_library_is_rebuilt(cache):
    lib = cache.library()
    data = lib.read_bytes()
    lib.write_bytes(data[: len(data) // 2])
    cache.assert_repaired(cache.run(), "does not match its checksum")


def test_library_overwritten_with_random_bytes_is_rebuilt(cache):
    lib = cache.library()
    noise = np.random.default_rng(11).bytes(lib.stat().st_size)
    lib.write_bytes(noise)
    cache.assert_repaired(cache.run(), "does not match its checksum")


def test_foreign_library_is_rebuilt_before_it_is_loaded(cache, tmp_path):
    shutil.copyfile(_foreign_library(tmp_path), cache.library())
    cache.assert_repaired(cache.run(), "does not match its checksum")


def test_foreign_library_with_a_valid_record_is_rebuilt_after_it_fails_to_load(cache, tmp_path):
    """A checksum record cannot vouch for the contents; the entry points are checked too."""
    lib = cache.library()
    shutil.copyfile(_foreign_library(tmp_path), lib)
    (lib.parent / (lib.name + ".sha256")).write_text(_sha(lib) + "\n")
    cache.assert_repaired(cache.run(), f"no entry point {NAME}_source_sha256")


def test_missing_checksum_record_is_rebuilt(cache):
    lib = cache.library()
    (lib.parent / (lib.name + ".sha256")).unlink(missing_ok=True)
    cache.assert_repaired(cache.run(), "has no checksum record")


def test_sasaki_build_recovers_from_a_damaged_cache(cache):
    """``sasaki build`` (restricted to NAME: the full set compiles for minutes)."""
    cache.library().write_bytes(b"\x7fELF" + bytes(100))
    code = f"""
        import sys
        import sasaki.layouts
        from sasaki.cli import main
        sasaki.layouts.SYSTEM_NAMES = ({NAME!r},)
        rc = main(["build"])
        print("OK" if rc == 0 else f"rc={{rc}}")
        sys.exit(rc)
    """
    r = cache.run(code)
    cache.assert_repaired(r, "does not match its checksum")
    assert f"{NAME}: ready" in r.stdout
    cache.log.unlink()
    r = cache.run()  # the repaired library then loads silently, without a compile
    assert r.returncode == 0 and not r.stderr.strip() and cache.compiles() == 0, r.stderr


def test_concurrent_loads_of_a_damaged_library_rebuild_once(cache):
    cache.library().write_bytes(b"")
    procs = [
        subprocess.Popen([sys.executable, "-c", textwrap.dedent(LOAD)], env=cache.env,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=str(REPO))
        for _ in range(4)
    ]
    outs = [p.communicate(timeout=600) for p in procs]
    assert all(p.returncode == 0 for p in procs) and all("OK" in o for o, _ in outs), outs
    warned = [e for _, e in outs if "rebuilding" in e]
    assert len(warned) == 1, outs  # the others waited on the lock and found it repaired
    assert cache.compiles() == 1
    lib = cache.library()
    assert (lib.parent / (lib.name + ".sha256")).read_text().strip() == _sha(lib)


def test_library_without_entry_points_after_a_rebuild_is_a_clear_error(cache, tmp_path):
    """A generated source that compiles to a library lacking the entry points: one
    rebuild, then a :class:`StaleLibraryError` naming the missing symbol."""
    src = build.embed_digest(
        f'#define SASAKI_SOURCE_SHA256 "{build.HASH_PLACEHOLDER}"\n'
        f"const char *{NAME}_source_sha256(void) {{ return SASAKI_SOURCE_SHA256; }}\n"
    )
    (tmp_path / f"c_{NAME}.c").write_text(src)
    code = f"""
        from sasaki.backends import load_c_library
        from sasaki.backends.c_backend import StaleLibraryError
        try:
            load_c_library({NAME!r}, {str(tmp_path)!r})
        except StaleLibraryError as e:
            assert "freshly built" in str(e) and "{NAME}_state_size" in str(e), e
            print("OK")
    """
    r = cache.run(code)
    assert r.returncode == 0 and "OK" in r.stdout, r.stdout + r.stderr
    lines = [line for line in r.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "rebuilding" in lines[0], lines
    assert cache.compiles() == 2  # the first build and exactly one rebuild
