"""sasaki.fileio: atomic writes with the permissions of a plain open()."""
from __future__ import annotations

import os
import stat

import numpy as np
import pytest

from sasaki import fileio


def _plain_open_mode(folder) -> int:
    """Permission bits a plain ``open(..., "w")`` gives under the current umask."""
    p = folder / "plain-open-reference"
    with open(p, "w"):
        pass
    mode = stat.S_IMODE(p.stat().st_mode)
    p.unlink()
    return mode


@pytest.fixture(params=[0o022, 0o077, 0o002])
def umask(request):
    old = os.umask(request.param)
    yield request.param
    os.umask(old)


class _Midway(Exception):
    pass


def _write_half_then_raise(tmp):
    with open(tmp, "wb") as fh:
        fh.write(b"half of the new")
        fh.flush()
    raise _Midway


def test_content_written(tmp_path):
    fileio.write_text(tmp_path / "a.txt", "π ≈ 3.14159\n")
    assert (tmp_path / "a.txt").read_bytes() == "π ≈ 3.14159\n".encode()
    data = bytes(range(256)) * 3
    assert fileio.write_bytes(tmp_path / "b.bin", data) == tmp_path / "b.bin"
    assert (tmp_path / "b.bin").read_bytes() == data
    a = np.arange(12.0).reshape(3, 4)
    fileio.write_via(tmp_path / "c.npz", lambda tmp: np.savez(tmp, a=a))
    with np.load(tmp_path / "c.npz") as z:
        assert np.array_equal(z["a"], a)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt", "b.bin", "c.npz"]


def test_overwrite_replaces_content(tmp_path):
    p = tmp_path / "s.json"
    fileio.write_text(p, "a much longer first version\n")
    fileio.write_text(p, "v2\n")
    assert p.read_text() == "v2\n"
    assert [q.name for q in tmp_path.iterdir()] == ["s.json"]


def test_writer_raising_midway_leaves_old_file_and_no_temporary(tmp_path):
    p = tmp_path / "summary.json"
    p.write_text("old\n")
    with pytest.raises(_Midway):
        fileio.write_via(p, _write_half_then_raise)
    assert p.read_text() == "old\n"
    assert [q.name for q in tmp_path.iterdir()] == ["summary.json"]
    # no old file: nothing at all is left
    q = tmp_path / "new.npz"
    with pytest.raises(_Midway):
        fileio.write_via(q, _write_half_then_raise)
    assert [r.name for r in tmp_path.iterdir()] == ["summary.json"]


def test_keyboard_interrupt_also_cleans_up(tmp_path):
    def interrupted(tmp):
        tmp.write_bytes(b"x")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        fileio.write_via(tmp_path / "a.csv", interrupted)
    assert list(tmp_path.iterdir()) == []


def test_permissions_are_those_of_plain_open(tmp_path, umask):
    expected = _plain_open_mode(tmp_path)
    assert expected == 0o666 & ~umask  # the reference itself honours the umask
    fileio.write_text(tmp_path / "a.md", "x")
    fileio.write_bytes(tmp_path / "b.bin", b"x")
    fileio.write_via(tmp_path / "c.npz", lambda tmp: np.savez(tmp, a=np.zeros(2)))
    # a writer that opens its own file by path keeps the mode of the temporary
    fileio.write_via(tmp_path / "d.txt", lambda tmp: open(tmp, "w").close())
    for name in ("a.md", "b.bin", "c.npz", "d.txt"):
        assert stat.S_IMODE((tmp_path / name).stat().st_mode) == expected, name


def test_overwrite_does_not_keep_old_permissions(tmp_path):
    # os.replace installs a new inode: a result file is never a mix of old
    # mode and new content
    p = tmp_path / "a.txt"
    p.write_text("old")
    p.chmod(0o600)
    fileio.write_text(p, "new")
    assert stat.S_IMODE(p.stat().st_mode) == _plain_open_mode(tmp_path)


def test_target_in_fresh_directory(tmp_path):
    p = tmp_path / "fresh" / "deeper" / "tracking.csv"
    fileio.write_text(p, "t,x\n0,1\n")
    assert p.read_text() == "t,x\n0,1\n"
    assert [q.name for q in p.parent.iterdir()] == ["tracking.csv"]


def test_temporary_is_a_sibling_with_the_target_suffix(tmp_path):
    seen = []

    def writer(tmp):
        seen.append(tmp)
        assert tmp.exists() and tmp.stat().st_size == 0
        tmp.write_bytes(b"ok")

    fileio.write_via(tmp_path / "nominal_cubic.npz", writer)
    (tmp,) = seen
    assert tmp.parent == tmp_path and tmp.suffix == ".npz" and tmp.name.startswith(".")
    assert not tmp.exists()


def test_publish_moves_a_finished_file(tmp_path):
    src = tmp_path / "scratch.so"
    src.write_bytes(b"\x7fELF")
    src.chmod(0o755)
    dst = tmp_path / "lib.so"
    dst.write_bytes(b"old")
    assert fileio.publish(src, dst) == dst
    assert dst.read_bytes() == b"\x7fELF" and not src.exists()
    assert stat.S_IMODE(dst.stat().st_mode) == 0o755  # the producer's mode is kept
