"""A built-in system loaded again comes from the first load unless its files or the
environment that chose its build changed; the metric's validation is kept by value."""
import numpy as np
import pytest

import sasaki.dynamics as dyn
from sasaki import validation
from sasaki.backends import build
from sasaki.errors import InputError

needs_cc = pytest.mark.skipif(not build.have_compiler(), reason="no C compiler")


def _counting(monkeypatch):
    calls = []
    real = dyn.load_c_library

    def counted(name, directory=None):
        calls.append(name)
        return real(name, directory)

    monkeypatch.setattr(dyn, "load_c_library", counted)
    return calls


@needs_cc
def test_a_second_load_skips_the_library_lookup(monkeypatch):
    first = dyn.load_system("se3_cubic", backend="c")
    calls = _counting(monkeypatch)
    assert dyn.load_system("se3_cubic", backend="c") is first
    assert calls == []


@needs_cc
def test_a_changed_c_source_is_loaded_again(monkeypatch):
    first = dyn.load_system("se3_cubic", backend="c")
    key = dyn._load_key("se3_cubic", "c")
    system, path, stamp = dyn._LOADED[key]
    # the file as if rewritten since: another modification time
    dyn._LOADED[key] = (system, path, (stamp[0] - 1, stamp[1]))
    calls = _counting(monkeypatch)
    again = dyn.load_system("se3_cubic", backend="c")
    assert calls == ["se3_cubic"]
    assert again.clib is first.clib  # the same file on disk: the same library
    assert dyn._LOADED[key][2] == stamp


@needs_cc
def test_another_compiler_in_the_environment_is_a_new_load(monkeypatch):
    dyn.load_system("se3_cubic", backend="c")
    calls = _counting(monkeypatch)
    monkeypatch.setenv("SASAKI_ISA_FLAGS", " ".join(build.isa_flags()))
    dyn.load_system("se3_cubic", backend="c")
    assert calls == ["se3_cubic"]


def test_the_backend_is_part_of_the_key():
    a = dyn.load_system("cubic", backend="numpy")
    assert a.backend == "numpy" and a.clib is None
    assert dyn.load_system("cubic", backend="numpy") is a


def test_an_accepted_metric_is_returned_as_a_new_array():
    M = np.diag([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    M[0, 1] = 1e-15  # asymmetric within the tolerance: symmetrised
    a = validation.spd(M, 6)
    b = validation.spd(M, 6)
    assert a is not b and a[0, 1] == a[1, 0] == 0.5e-15
    a[0, 0] = -1.0
    assert validation.spd(M, 6)[0, 0] == 1.0


def test_a_refused_metric_is_refused_every_time():
    M = np.diag([1.0, 2.0, 3.0, 4.0, 5.0, -6.0])
    for _ in range(2):
        with pytest.raises(InputError, match="positive definite"):
            validation.spd(M, 6)
    good = np.eye(6)
    validation.spd(good, 6)
    with pytest.raises(InputError, match="shape"):
        validation.spd(good, 3)
