"""Shared pytest fixtures.

Markers (registered in pyproject.toml):

``slow``
    exhaustive or network/build-heavy checks, run by ``make test-slow``
    (deselected by default through ``addopts``).
``numpy_only``
    tests that must pass with the pure-numpy backend and no C compiler;
    ``make test`` runs them a second time with ``SASAKI_BACKEND=numpy
    CC=/nonexistent``.  They exercise the runtime, so they must not need the
    sympy derivation (``toys.source_for`` / ``all_systems``): read layouts
    from :mod:`sasaki.layouts` instead.
``faults``
    the sweep store under faults (concurrent writers, damaged parts) with the
    real CLI on a process pool, run by ``make test-faults`` (deselected by
    default through ``addopts``).

Parallel runs: ``make test`` runs pytest with ``-n 2 --dist loadgroup``
(pytest-xdist).  Tests that use the cached sympy derivations
(``sasaki.derive.pipeline.derive``, ``normal_forms``, ``all_systems``, the
paper check) carry ``pytest.mark.xdist_group("derive")``, so they run in one
worker and share its caches instead of re-deriving in both.
"""
from __future__ import annotations

import os

# One BLAS thread per process, before numpy is imported here and in the xdist
# workers (which inherit this environment): the two workers of `make test` share
# two cores, and OpenBLAS's spinning pool made small LAPACK calls 10-100x slower
# (docs/benchmarks.md, "Minimum command": scipy's expm took ~8 ms a call beside one
# busy process).  Results do not change: these are tiny matrices.
for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import signal  # noqa: E402

# Ctrl-C as a terminal delivers it: a suite started in the background of a shell
# (`make test &`, some CI runners) inherits SIGINT ignored, and every command the tests
# start would ignore it too, so the tests of the commands' Ctrl-C (exit 130, one line)
# would see them run on.  A handler here is reset to the default in each child.
signal.signal(signal.SIGINT, signal.default_int_handler)

from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import pytest  # noqa: E402

REPO_ROOT = Path(__file__).resolve().parents[1]


def pytest_addoption(parser):
    parser.addoption(
        "--update-golden", action="store_true", default=False,
        help="rewrite tests/golden/ from the code generator (tests/test_golden.py)",
    )


@pytest.fixture
def rng() -> np.random.Generator:
    """A seeded generator, so every random test is reproducible."""
    return np.random.default_rng(20240601)


@pytest.fixture
def no_compute(monkeypatch):
    """Make any boundary solve a test failure: a command's refusals must come
    before the work (``sasaki.experiment.plan`` is what every command solves through)."""
    from sasaki import experiment

    def forbidden(*a, **k):
        raise AssertionError("the command computed before refusing")

    monkeypatch.setattr(experiment, "plan", forbidden)


@pytest.fixture(scope="session")
def repo_root() -> Path:
    """The repository checkout the tests run from."""
    return REPO_ROOT


@pytest.fixture(scope="session")
def clean_env() -> dict[str, str]:
    """The environment without PYTHONPATH/PYTHONHOME, for subprocesses that
    must not see the repository through the environment."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    env["PIP_DISABLE_PIP_VERSION_CHECK"] = "1"
    env["PIP_NO_INPUT"] = "1"
    return env


#: Test modules whose helpers derive the systems through ``toys.source_for``
#: (``_bvp_helpers._system`` does, only for the directory): grouped with the
#: derive-heavy tests so the ~70 s ``all_systems()`` runs in one worker, not
#: in both.  Drop an entry once its helpers stop deriving.
_DERIVING_MODULES = ("test_bvp.py", "test_integrate.py")


@pytest.hookimpl(tryfirst=True)  # before xdist's hook, which reads the groups
def pytest_collection_modifyitems(config, items):
    for item in items:
        if item.path.name in _DERIVING_MODULES and not list(item.iter_markers("xdist_group")):
            item.add_marker(pytest.mark.xdist_group("derive"))
