"""The bust's tables on disk: written once, read back, rebuilt when missing, damaged or stale."""

import numpy as np
import pytest

from hairsketch.core import bust as bust_mod
from hairsketch.core import bust_cache
from hairsketch.core.bust import Bust


def _ball(shift=0.0):
    trimesh = pytest.importorskip("trimesh")
    m = trimesh.creation.icosphere(subdivisions=2, radius=0.12)
    return Bust(m.vertices + [shift, 1.6, 0.0], m.faces, name="ball")


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("HAIRSKETCH_CACHE_DIR", str(tmp_path / "cache"))
    return tmp_path / "cache"


def test_cache_dir_respects_xdg(monkeypatch, tmp_path):
    monkeypatch.delenv("HAIRSKETCH_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert bust_cache.cache_dir() == tmp_path / "hairsketch"
    monkeypatch.setenv("HAIRSKETCH_CACHE_DIR", "off")
    assert bust_cache.cache_dir() is None


def test_tables_are_written_once_and_read_back(cache, monkeypatch):
    first = _ball().sdf_grid
    (folder,) = cache.iterdir()
    assert folder.name.startswith(f"bust-v{bust_cache.VERSION}-") and (folder / "sdf.npy").is_file()

    def refuse(*a, **k):
        raise AssertionError("recomputed although cached")

    monkeypatch.setattr(bust_mod, "mesh_sdf_grid", refuse)
    again = _ball().sdf_grid  # a new process would see a new Bust object: read from disk
    assert np.array_equal(again, first) and not again.flags.writeable


def test_damaged_missing_or_stale_tables_are_rebuilt(cache, monkeypatch):
    b = _ball()
    good = b.sdf_grid.copy()
    (folder,) = cache.iterdir()
    (folder / "sdf.npy").write_bytes(b"garbage")
    assert np.array_equal(_ball().sdf_grid, good)  # damaged: recomputed
    assert np.array_equal(np.load(folder / "sdf.npy"), good)  # and rewritten
    np.save(folder / "sdf.npy", np.zeros((2, 2, 2), np.float32))  # the wrong shape
    assert np.array_equal(_ball().sdf_grid, good)
    assert _ball(shift=0.01).sdf_grid.shape  # another mesh: a folder of its own
    assert len(list(cache.iterdir())) == 2
    monkeypatch.setattr(bust_cache, "VERSION", bust_cache.VERSION + 1)  # the code changed: not read
    monkeypatch.setattr(bust_mod, "mesh_sdf_grid", lambda v, f, box: np.full(box.grid_shape, 7.0, np.float32))
    assert (_ball().sdf_grid == 7.0).all()


def test_an_unwritable_cache_only_costs_time(tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    monkeypatch.setenv("HAIRSKETCH_CACHE_DIR", str(blocker))
    assert _ball().sdf_grid.shape == _ball().sdf_box.grid_shape
