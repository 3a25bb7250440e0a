import numpy as np
import pytest

from hairsketch.core.frame import View
from hairsketch.core.sketch import Sketch
from hairsketch.core.strands import Strands
from hairsketch.session.operations import OperationError, State, make_op, strands_outputs
from hairsketch.session.replay import Tolerances, compare_outputs, strand_distance
from hairsketch.session.session import Session


def _sketch(view=View(), shift=0.0):
    mask = (np.array([[30.0, 20], [100, 20], [100, 90], [30, 90]]) + shift,)
    strokes = (np.array([[60.0, 25], [62, 60], [58, 85]]) + shift,)
    return Sketch((128, 128), view, mask, strokes)


def _fake_build(seed=0):
    rng = np.random.default_rng(seed)
    s = Strands.from_array(rng.normal(size=(5, 4, 3)).astype(np.float32))
    return make_op(
        "build",
        {"roots": 5},
        {
            "orientation": rng.normal(size=(2, 8, 8)).astype(np.float32),
            "field": rng.normal(size=(3, 4, 4, 4)).astype(np.float32),
            "field_view": View().to_dict(),
            **strands_outputs(s),
        },
    )


def _session():
    s = Session()
    s.do("sketch", {"sketch": _sketch().to_dict()})
    s.record(_fake_build())
    s.do("view", View(90, 0, 0).to_dict())
    s.do("sketch", {"sketch": _sketch(View(90, 0, 0), 3.0).to_dict()})
    return s


def test_states_fold_the_operations():
    s = _session()
    st = s.state
    assert st.view == View(90, 0, 0) and len(st.sketches) == 2
    assert st.sketch.equals(_sketch(View(90, 0, 0), 3.0))
    assert len(st.strands) == 5 and st.field.shape == (3, 4, 4, 4)


def test_undo_then_redo_is_the_identity_and_costs_no_recompute():
    s = _session()
    states = [s.state]
    for _ in range(len(s)):
        states.append(s.undo())
    assert states[-1].strands is None and not s.can_undo
    with pytest.raises(OperationError, match="nothing to undo"):
        s.undo()
    for k in range(len(s)):
        assert s.redo() is states[-2 - k]  # the very same state object
    assert not s.can_redo
    with pytest.raises(OperationError, match="nothing to redo"):
        s.redo()


def test_a_new_operation_after_undo_clears_redo():
    s = _session()
    s.undo()
    s.undo()
    assert s.can_redo and len(s) == 4
    s.do("view", View(0, 20, 0).to_dict())
    assert not s.can_redo and len(s) == 3 and s.cursor == 3
    assert s.state.view == View(0, 20, 0) and s.state.strands is not None


def test_from_doc_refolds_the_same_state():
    s = _session()
    s.undo()
    t = Session.from_doc(s.to_doc())
    assert t.cursor == s.cursor and len(t) == len(s)
    assert t.state.view == s.state.view and t.state.strands.equals(s.state.strands)
    t.redo()
    assert t.state.sketch.equals(_sketch(View(90, 0, 0), 3.0))


def test_bad_operations_are_refused_clearly():
    s = Session()
    with pytest.raises(OperationError, match="unknown operation 'paint'"):
        s.do("paint")
    with pytest.raises(OperationError, match="no sketch in this view"):
        s.do("build")
    with pytest.raises(OperationError, match="view"):
        s.do("view", {"yaw": "left"})
    doc = _session().to_doc()
    del doc["operations"][1]["outputs"]["field"]
    with pytest.raises(OperationError, match=r"operation 1 \(build\).*field"):
        Session.from_doc(doc)


def test_compare_outputs_names_what_moved():
    a = _fake_build(0)["outputs"]
    assert all(f.ok for f in compare_outputs(a, a))
    b = {**a, "field": a["field"] + 0.01}
    moved = [f.name for f in compare_outputs(a, b) if not f.ok]
    assert moved == ["field max error"]
    s = Strands(a["points"], a["offsets"])
    c = {**a, "points": a["points"] + np.float32(0.01)}
    figs = {f.name: f for f in compare_outputs(a, c, Tolerances(points=1e-3))}
    assert not figs["strand distance"].ok and figs["strand count"].ok
    assert strand_distance(s, s) == 0.0
    assert State().sketch is None


def test_compare_outputs_of_a_cut_allow_a_strand_at_the_stroke_within_the_count_tolerance():
    rng = np.random.default_rng(0)
    keep = rng.integers(2, 30, 500)
    idx = np.flatnonzero(rng.random(500) < 0.3)
    a = {"keep": keep, "cut_index": idx, "cut_t": rng.random(len(idx)), "n_cut": len(idx), "n_removed": 0}
    assert all(f.ok for f in compare_outputs(a, a))
    one = {**a, "keep": keep.copy(), "cut_index": idx[1:], "cut_t": a["cut_t"][1:]}  # one strand not cut
    one["keep"][idx[0]] += 3
    figs = {f.name: f for f in compare_outputs(a, one)}
    assert figs["strands cut differently"].value == pytest.approx(1 / 500)
    assert all(f.ok for f in figs.values())
    many = {**one, "keep": keep + (np.arange(500) < 20)}  # 20 strands keep another vertex count
    assert [f.name for f in compare_outputs(a, many) if not f.ok] == ["strands cut differently"]
    moved = {**a, "cut_t": a["cut_t"] + 0.01}
    assert [f.name for f in compare_outputs(a, moved) if not f.ok] == ["cut_t max error"]
    removed = {**a, "n_removed": 30}
    assert [f.name for f in compare_outputs(a, removed) if not f.ok] == ["n_removed change"]
    short = {**a, "keep": keep[:-1]}
    assert [f.name for f in compare_outputs(a, short) if not f.ok] == ["keep shape"]


def test_save_load_round_trip_and_journal_recovery(tmp_path):
    s = Session({"title": "t"}, journal=tmp_path / "auto.journal")
    s.do("sketch", {"sketch": _sketch().to_dict()})
    s.record(_fake_build())
    s.do("view", View(45, 0, 0).to_dict())
    s.undo()
    s.save(tmp_path / "a.hairsession")
    t = Session.load(tmp_path / "a.hairsession")
    assert t.cursor == 2 and len(t) == 3 and t.meta == {"title": "t"}
    for a, b in zip(s.operations, t.operations, strict=True):
        assert a["kind"] == b["kind"]
        for k, v in a["outputs"].items():
            w = b["outputs"][k]
            assert (np.array_equal(v, w) and v.dtype == w.dtype) if isinstance(v, np.ndarray) else v == w
    # a crash: the journal alone brings back every step and the cursor
    r = Session.recover(tmp_path / "auto.journal")
    assert r.cursor == 2 and len(r) == 3 and r.state.strands.equals(s.state.strands)
    with pytest.raises(ValueError, match="exists"):
        Session(journal=tmp_path / "auto.journal")


# -- a journal that writes behind (the app's) ---------------------------------------------------------


def _steps(s):
    s.do("view", View(10.0).to_dict())
    s.record(_fake_build(1))
    s.do("view", View(30.0).to_dict())
    s.undo()
    s.record(_fake_build(2))  # drops the redo branch
    s.undo()
    s.redo()


def test_a_journal_written_behind_holds_the_same_bytes_as_one_written_at_once(tmp_path):
    at_once = Session({"t": 1}, journal=tmp_path / "a.journal")
    behind = Session({"t": 1}, journal=tmp_path / "b.journal")
    behind._journal.write_behind()
    _steps(at_once)
    _steps(behind)
    behind.flush_journal()
    assert behind._journal.pending == 0
    assert (tmp_path / "b.journal").read_bytes() == (tmp_path / "a.journal").read_bytes()
    r = Session.recover(tmp_path / "b.journal")
    assert r.cursor == behind.cursor and len(r) == len(behind) == 3
    assert r.state.strands.equals(behind.state.strands)
    behind.record(_fake_build(3))
    behind.close()  # close writes what is still queued
    assert len(Session.recover(tmp_path / "b.journal")) == 4


# A process that journals behind, waits for 3 steps to be on disk, hands over 20 more and is killed at once.
_KILLED = """
import os, signal, sys
from hairsketch.core.frame import View
from hairsketch.session.session import Session
s = Session(journal=sys.argv[1])
s._journal.write_behind()
for yaw in (1.0, 2.0, 3.0):
    s.do("view", View(yaw).to_dict())
s.flush_journal()
for k in range(20):
    s.do("view", View(10.0 + k).to_dict())
os.kill(os.getpid(), signal.SIGKILL)
"""


def test_a_crash_with_records_queued_leaves_every_flushed_step_and_an_ordered_prefix(tmp_path):
    import os
    import subprocess
    import sys
    from pathlib import Path

    from hairsketch.session.journal import recover_journal

    root = Path(__file__).resolve().parents[1]
    path = tmp_path / "killed.journal"
    env = dict(os.environ, PYTHONPATH=str(root))
    r = subprocess.run([sys.executable, "-c", _KILLED, str(path)], env=env, capture_output=True, timeout=60)
    assert r.returncode == -9, r.stderr
    yaws = [op["params"]["yaw"] for op in recover_journal(path)["operations"]]
    wanted = [1.0, 2.0, 3.0] + [10.0 + k for k in range(20)]
    assert len(yaws) >= 3 and yaws == wanted[: len(yaws)]  # what was flushed, then steps in order


def test_a_failed_write_behind_is_raised_by_the_next_step_and_keeps_the_journal_readable(
    tmp_path, monkeypatch
):
    from hairsketch.session import journal as journal_mod
    from hairsketch.session.fileformat import SessionFileError

    s = Session(journal=tmp_path / "auto.journal")
    s._journal.write_behind()
    s.do("view", View(10.0).to_dict())
    s.flush_journal()

    def full(fd):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(journal_mod.os, "fsync", full)
    s.record(_fake_build(1))  # handed over: fails on the writer thread
    with pytest.raises(SessionFileError, match="No space left on device"):
        s.flush_journal()
    with pytest.raises(SessionFileError, match="No space left on device"):
        s.do("view", View(20.0).to_dict())
    monkeypatch.undo()
    s.close()
    doc = Session.recover(tmp_path / "auto.journal")
    assert len(doc) == 1 and doc.state.view == View(10.0)  # the partial record was taken back


def test_a_held_journal_writes_on_release_on_flush_or_after_hold_max(tmp_path, monkeypatch):
    """The app holds the writer while it shows a new hair: records wait, then are written in order."""
    import time

    from hairsketch.session import journal as J

    path = tmp_path / "a.journal"
    s = Session(journal=path)
    s._journal.write_behind()
    s.do("view", View(10.0).to_dict())
    s.flush_journal()
    size = path.stat().st_size
    s._journal.hold()
    s.do("view", View(20.0).to_dict())
    time.sleep(0.3)
    assert s._journal.pending == 1 and path.stat().st_size == size  # held (HOLD_MAX_S is 2 s)
    s._journal.release()
    s.flush_journal()
    assert s._journal.pending == 0 and Session.recover(path).state.view == View(20.0)
    s._journal.hold()
    s.do("view", View(30.0).to_dict())
    s.flush_journal()  # a flush does not wait for a release
    assert Session.recover(path).state.view == View(30.0)
    monkeypatch.setattr(J, "HOLD_MAX_S", 0.1)
    s._journal.hold()  # never released: written after HOLD_MAX_S all the same
    s.do("view", View(40.0).to_dict())
    end = time.perf_counter() + 20
    while s._journal.pending and time.perf_counter() < end:
        time.sleep(0.02)
    assert s._journal.pending == 0 and Session.recover(path).state.view == View(40.0)
    s.close()


def test_a_new_edit_records_its_outline_and_one_recorded_without_it_means_add(monkeypatch):
    """An Update takes its view's mask as the hair's outline in full: a new ``edit`` says so in
    its params; one recorded before the key replays as the older join (pipeline module doc)."""
    import hairsketch.pipeline as pipeline
    from hairsketch.session.operations import KINDS

    assert make_op("edit", {"roots": 5})["params"] == {"roots": 5, "outline": "full"}
    assert make_op("edit", {"outline": "add"})["params"]["outline"] == "add"
    assert "outline" not in make_op("build", {"roots": 5})["params"]
    seen = []

    def update_view(strands, sketch, **nets):
        seen.append(nets["outline"])
        raise pipeline.BuildError("stopped here")

    monkeypatch.setattr(pipeline, "update_view", update_view)
    state = _session().state
    for params in ({"roots": 5}, make_op("edit", {"roots": 5})["params"]):
        with pytest.raises(pipeline.BuildError, match="stopped here"):
            KINDS["edit"].compute(state, params)
    assert seen == ["add", "full"]
    with pytest.raises(OperationError, match="params.outline must be 'full' or 'add', got 'all'"):
        _session().do("edit", {"outline": "all"})


def test_a_views_sketch_is_stale_once_the_hair_is_built_or_updated_from_another_view():
    s = _session()  # a front sketch and its build, then a side sketch
    assert not s.sketch_is_stale()  # the side's sketch came after the build
    s.do("view", View().to_dict())
    assert not s.sketch_is_stale()  # the front's sketch is the one the hair was built from
    s.do("view", View(90, 0, 0).to_dict())
    s.record(_fake_build())  # the hair built again, from the side
    s.do("view", View().to_dict())
    assert s.sketch_is_stale()  # the front's mask predates the hair now
    s.do("sketch", {"sketch": _sketch(shift=1.0).to_dict()})
    assert not s.sketch_is_stale()
    s.undo()
    assert s.sketch_is_stale()
