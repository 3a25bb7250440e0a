"""Replay of the shipped sample sessions (real networks, real growth)."""

from pathlib import Path

import numpy as np
import pytest
import torch

from hairsketch.cli import main
from hairsketch.session.fileformat import load_session, save_session
from hairsketch.session.replay import replay

SESSIONS = sorted((Path(__file__).resolve().parents[1] / "samples" / "sessions").glob("*.hairsession"))


def test_there_are_samples():
    assert {p.name for p in SESSIONS} >= {"single_view.hairsession", "with_undo.hairsession"}


@pytest.fixture
def sample_threads():
    """Torch at the thread count the samples were made with (samples/make_sessions.py), whatever
    an earlier test in this process set (some pin 1)."""
    before = torch.get_num_threads()
    torch.set_num_threads(2)
    yield
    torch.set_num_threads(before)


@pytest.mark.parametrize("path", SESSIONS, ids=lambda p: p.stem)
def test_every_sample_replays_within_tolerance(path, capsys, sample_threads):
    assert main(["replay", str(path), "--check"]) == 0
    out = capsys.readouterr().out
    assert "FAIL" not in out and out.count(" ok ") == len(load_session(path)["operations"])


def test_replay_does_not_depend_on_the_thread_count():
    doc = load_session(SESSIONS[0])
    before = torch.get_num_threads()
    try:
        torch.set_num_threads(1)
        reports, _, _ = replay(doc)
    finally:
        torch.set_num_threads(before)
    assert all(r.ok for r in reports), [r.line() for r in reports]


def test_an_altered_output_is_named(tmp_path, capsys):
    doc = load_session(SESSIONS[0])
    i = next(k for k, op in enumerate(doc["operations"]) if op["kind"] == "build")
    op = doc["operations"][i]
    field = np.array(op["outputs"]["field"])
    field[:, 10, 20, 20] += 0.5
    doc["operations"][i] = {**op, "outputs": {**op["outputs"], "field": field}}
    bad = tmp_path / "bad.hairsession"
    save_session(bad, doc)
    with pytest.raises(SystemExit) as exit_:
        main(["replay", str(bad), "--check"])
    assert exit_.value.code == 1
    captured = capsys.readouterr()
    assert f"operation {i} (build): field max error" in captured.err
    assert "MOVED" in captured.out


def test_replay_exports_and_updates(tmp_path, capsys):
    copy = tmp_path / "s.hairsession"
    copy.write_bytes(SESSIONS[0].read_bytes())
    out = tmp_path / "hair.abc"
    pytest.importorskip("alembic3d")
    assert main(["replay", str(copy), "--export", str(out), "--update"]) == 0
    assert out.stat().st_size > 1000 and "updated the stored outputs" in capsys.readouterr().out
    assert main(["replay", str(copy), "--check"]) == 0
