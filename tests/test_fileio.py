import os
import subprocess
import sys

import pytest

from hairsketch.fileio import atomic_write


def test_atomic_write_bytes_and_writer(tmp_path):
    p = tmp_path / "a.bin"
    atomic_write(p, b"one")
    atomic_write(p, lambda f: f.write(b"two"))
    assert p.read_bytes() == b"two"
    assert (os.stat(p).st_mode & 0o777) == 0o666 & ~_umask()
    assert [x.name for x in tmp_path.iterdir()] == ["a.bin"]


def test_failed_write_keeps_the_old_file(tmp_path):
    p = tmp_path / "a.bin"
    atomic_write(p, b"old")

    def boom(f):
        f.write(b"half")
        raise RuntimeError("disk full")

    with pytest.raises(RuntimeError):
        atomic_write(p, boom)
    assert p.read_bytes() == b"old" and len(list(tmp_path.iterdir())) == 1


def test_killed_mid_write_keeps_the_old_file(tmp_path):
    p = tmp_path / "a.bin"
    atomic_write(p, b"old")
    code = (
        "import os, signal\n"
        "from hairsketch.fileio import atomic_write\n"
        "def w(f):\n"
        "    f.write(b'x' * 1000); f.flush(); os.kill(os.getpid(), signal.SIGKILL)\n"
        f"atomic_write({str(p)!r}, w)\n"
    )
    r = subprocess.run([sys.executable, "-c", code])
    assert r.returncode != 0
    assert p.read_bytes() == b"old"


def _umask():
    m = os.umask(0)
    os.umask(m)
    return m
