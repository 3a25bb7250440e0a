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


def test_check_judges_each_operation_on_the_recorded_state_before_it(monkeypatch):
    """A build that comes out a strand apart (within tolerance, as on another CPU) does not move the
    edit's input under --check; chained (a plain re-run) it does."""
    from dataclasses import replace

    from hairsketch.session import operations

    doc = load_session(next(p for p in SESSIONS if p.stem == "two_view"))
    build = next(op for op in doc["operations"] if op["kind"] == "build")
    edit = next(op for op in doc["operations"] if op["kind"] == "edit")

    def noisy_build(state, params, progress=None):  # the recorded build, its first strand 5 mm off
        out = dict(build["outputs"])
        points = np.array(out["points"])
        points[: out["offsets"][1]] += [0.005, 0.0, 0.0]
        return {**out, "points": points}

    seen = []

    def edit_seen(state, params, progress=None):
        seen.append(np.array(state.strands.points))
        return edit["outputs"]

    kinds = dict(operations.KINDS)
    kinds["build"] = replace(kinds["build"], compute=noisy_build)
    kinds["edit"] = replace(kinds["edit"], compute=edit_seen)
    monkeypatch.setattr("hairsketch.session.replay.KINDS", kinds)
    reports, _, _ = replay(doc)
    assert all(r.ok for r in reports), [r.line() for r in reports]
    np.testing.assert_array_equal(seen[-1], build["outputs"]["points"])
    replay(doc, chained=True)
    assert np.abs(seen[-1] - build["outputs"]["points"]).max() == pytest.approx(0.005, abs=1e-6)


def test_replay_exports_and_updates(tmp_path, capsys):
    copy = tmp_path / "s.hairsession"
    copy.write_bytes(SESSIONS[0].read_bytes())
    out = tmp_path / "hair.abc"
    pytest.importorskip("alembic3d")
    assert main(["replay", str(copy), "--export", str(out), "--update"]) == 0
    assert out.stat().st_size > 1000 and "updated the stored outputs" in capsys.readouterr().out
    assert main(["replay", str(copy), "--check"]) == 0
