import os
import shutil
import tempfile

import pytest

from hairsketch.dataset.build import BuildConfig, build_dataset
from hairsketch.dataset.samples import SampleConfig

#: Five styles (styles 0-3 train, style 4 val), two views each, few strands.
TRAIN_DATA = BuildConfig(
    styles=5, scale="half", n_strands=400, n_vertices=30, styles_per_shard=2, sample=SampleConfig(views=2)
)


@pytest.fixture(scope="session")
def train_data(tmp_path_factory):
    """A tiny dataset with a train and a val split, built once per test session."""
    out = tmp_path_factory.mktemp("train_data")
    build_dataset(out, TRAIN_DATA, workers=1, progress=False)
    return out


@pytest.fixture(scope="session")
def bust():
    """The default bust (read-only: nothing a test does may change it)."""
    from hairsketch.core.bust import Bust

    return Bust.default()


@pytest.fixture(scope="session")
def wavy_tenth():
    """Every tenth strand of samples/hair/wavy.data: real grown hair, quick to edit."""
    import numpy as np

    from hairsketch.strands.io import load_strands

    s = load_strands("samples/hair/wavy.data")
    return s.subset(np.arange(0, len(s), 10))


#: Test modules that open the app's dearpygui window in their process.
WINDOW_MODULES = ("test_app.py", "test_app_tools.py")


def pytest_collection_modifyitems(config, items):
    """The window's tests first: dearpygui's window crashes a process in which a moderngl EGL context
    was made before it (tests/test_strand_gl.py), so with ``-n 2`` no worker may get a window test after
    a GL one; handed out in collection order, the window tests all go out first. Then the opt-in
    groups: a test marked ``hostile_full`` or ``blender`` runs only when ``-m`` names it."""
    items.sort(key=lambda item: item.path.name not in WINDOW_MODULES)  # stable: the order otherwise kept
    chosen = config.getoption("markexpr") or ""
    for marker in ("hostile_full", "blender"):
        if marker in chosen:
            continue
        skip = pytest.mark.skip(reason=f"opt-in: run with -m {marker}")
        for item in items:
            if marker in item.keywords:
                item.add_marker(skip)


def pytest_configure(config):
    """Tests never touch the user's cache: a fresh XDG_CACHE_HOME (bust tables, app journals)."""
    os.environ.pop("HAIRSKETCH_CACHE_DIR", None)
    os.environ.pop("HAIRSKETCH_JOURNAL_DIR", None)
    config._hairsketch_cache = tempfile.mkdtemp(prefix="hairsketch-test-cache-")
    os.environ["XDG_CACHE_HOME"] = config._hairsketch_cache


def pytest_unconfigure(config):
    shutil.rmtree(getattr(config, "_hairsketch_cache", ""), ignore_errors=True)
