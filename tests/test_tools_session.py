"""The tool operations in a session: compute, compact outputs, undo, save/load, replay --check."""

from pathlib import Path

import numpy as np
import pytest

from hairsketch.core.frame import View
from hairsketch.session.operations import KINDS, make_op, strands_from, strands_outputs
from hairsketch.session.replay import replay
from hairsketch.session.session import Session
from hairsketch.strands.io import load_strands
from hairsketch.tools.cut import cut_strands
from hairsketch.tools.errors import ToolError
from hairsketch.tools.project import project_points
from hairsketch.tools.select import select_on_scalp
from hairsketch.tools.trim import trim_by_lasso

WAVY = Path(__file__).resolve().parents[1] / "samples" / "hair" / "wavy.data"
SIZE = [512, 512]
CUT = {"stroke": [[100, 380], [256, 400], [420, 380]], "image_size": SIZE}
TRIM = {"lasso": [[0, 430], [512, 430], [512, 512], [0, 512]], "image_size": SIZE}
SCALP = {"how": "scalp", "lasso": [[150, 20], [370, 20], [370, 160], [150, 160]], "image_size": SIZE}


@pytest.fixture(scope="module")
def hair():
    return load_strands(WAVY).subset(np.arange(0, 4000, 4))  # 1,000 strands


def _build_op(hair):
    return make_op(
        "build",
        {"roots": len(hair)},
        {
            "orientation": np.zeros((2, 8, 8), np.float32),
            "field": np.zeros((3, 4, 4, 4), np.float32),
            "field_view": View().to_dict(),
            **strands_outputs(hair),
        },
    )


def _session(hair):
    s = Session()
    s.record(_build_op(hair))
    return s


def _states_equal(a, b):
    sel_eq = (a.selection is None and b.selection is None) or (
        a.selection is not None and b.selection is not None and np.array_equal(a.selection, b.selection)
    )
    return a.strands.equals(b.strands) and sel_eq and a.view == b.view


def _undo_and_reload(s, tmp_path, before):
    """Undo restores the input exactly; redo and a saved file give the result back exactly."""
    after = s.state
    s.undo()
    assert _states_equal(s.state, before)
    s.redo()
    assert _states_equal(s.state, after)
    path = tmp_path / "s.hairsession"
    s.save(path)
    assert _states_equal(Session.load(path).state, after)


def test_cut_op(hair, tmp_path):
    s = _session(hair)
    before = s.state
    state = s.do("cut", CUT)
    direct = cut_strands(hair, CUT["stroke"], View(), (512, 512))
    assert state.strands.equals(direct.strands) and direct.n_cut > 50
    op = s.operations[-1]
    assert set(op["outputs"]) == {"keep", "cut_index", "cut_t", "n_cut", "n_removed"}
    assert op["outputs"]["keep"].shape == (len(hair),)
    _undo_and_reload(s, tmp_path, before)


def test_trim_op_and_the_selection_follows(hair, tmp_path):
    s = _session(hair)
    s.do("select", SCALP)
    sel = s.state.selection
    assert sel is not None and sel.sum() > 20
    before = s.state
    state = s.do("trim", TRIM)
    direct = trim_by_lasso(hair, TRIM["lasso"], View(), (512, 512))
    assert state.strands.equals(direct.strands)
    stays = (direct.keep + np.isin(np.arange(len(hair)), direct.cut_index)) >= 2
    np.testing.assert_array_equal(state.selection, sel[stays])
    xy, _ = project_points(state.strands.points, View(), (512, 512))
    assert xy[:, 1].max() < 430.5
    _undo_and_reload(s, tmp_path, before)


def test_select_ops_combine(hair, tmp_path):
    s = _session(hair)
    before = s.state
    a = s.do("select", SCALP).selection
    np.testing.assert_array_equal(a, select_on_scalp(hair, _lasso(SCALP["lasso"]), View()))
    _undo_and_reload(s, tmp_path, before)
    side = {**SCALP, "view": View(90).to_dict(), "mode": "add"}
    b = s.do("select", side).selection
    assert b.sum() > a.sum() and not (a & ~b).any()
    c = s.do("select", {"mode": "invert"}).selection
    np.testing.assert_array_equal(c, ~b)
    assert s.do("select", {"mode": "clear"}).selection is None
    stroke = project_points(hair.strand(10), View(), (512, 512))[0]
    d = s.do("select", {"how": "stroke", "stroke": stroke, "image_size": SIZE}).selection
    assert d[10]


def _lasso(poly):
    from hairsketch.tools.trim import lasso_mask

    return lasso_mask(poly, (512, 512))


def test_deform_lengthen_color_ops(hair, tmp_path):
    s = _session(hair)
    s.do("select", SCALP)
    sel = s.state.selection
    before = s.state
    grab = hair.points[hair.offsets[np.flatnonzero(sel)[0]] + 30][None]
    handle = project_points(grab, View(), (512, 512))[0][0]
    target = (handle + [0, -30]).tolist()
    drag = {"handle": handle.tolist(), "target": target, "radius": 40.0, "image_size": SIZE}
    state = s.do("deform", drag)
    unsel = np.repeat(~sel, hair.counts)
    np.testing.assert_array_equal(state.strands.points[unsel], hair.points[unsel])
    assert not np.array_equal(state.strands.points[~unsel], hair.points[~unsel])
    _undo_and_reload(s, tmp_path, before)
    before = s.state
    state = s.do("lengthen", {"factor": 1.5})
    ratio = state.strands.lengths[sel] / before.strands.lengths[sel]
    np.testing.assert_allclose(ratio, 1.5, rtol=0.02)
    np.testing.assert_allclose(state.strands.lengths[~sel], before.strands.lengths[~sel])
    _undo_and_reload(s, tmp_path, before)
    before = s.state
    state = s.do("color", {"root": [0.1, 0.05, 0.02], "tip": [0.9, 0.7, 0.3]})
    assert state.strands.per_vertex_colors
    vc = state.strands.vertex_colors
    tips = state.strands.offsets[1:][sel] - 1
    np.testing.assert_allclose(vc[tips], np.tile([0.9, 0.7, 0.3], (len(tips), 1)), atol=1e-6)
    _undo_and_reload(s, tmp_path, before)
    # all hair (no selection) and a texture
    s.do("select", {"mode": "clear"})
    state = s.do("color", {"texture": np.full((8, 8, 3), 0.5, np.float32)})
    np.testing.assert_allclose(state.strands.vertex_colors, 0.5, atol=1e-6)


@pytest.mark.parametrize(
    "kind, params, match",
    [
        ("cut", {"stroke": [[0, 5], [30, 5]], "image_size": SIZE}, "crosses no strand"),
        ("cut", {"image_size": SIZE}, "need 'stroke'"),
        ("trim", {"lasso": [[0, 0], [10, 0], [10, 10]], "image_size": SIZE}, "removes no hair"),
        ("trim", {**TRIM, "mode": "add"}, "needs an Update"),
        ("select", {**SCALP, "lasso": [[0, 500], [10, 500], [10, 510]]}, "no root"),
        ("select", {"how": "x"}, "'how'"),
        ("deform", {"handle": [1, 1], "target": [2, 2], "radius": 5}, "nothing is selected"),
        ("lengthen", {"factor": 0}, "factor"),
        ("lengthen", {"factor": -1.0}, "factor"),
        ("color", {"root": [1.2, 0, 0]}, "out of range"),
        ("color", {}, "root"),
    ],
)
def test_bad_input_changes_nothing(hair, kind, params, match):
    s = _session(hair)
    state, n = s.state, len(s)
    with pytest.raises(ToolError, match=match):
        s.do(kind, params)
    assert len(s) == n and s.state is state


@pytest.mark.parametrize("kind", ["cut", "trim", "select", "deform", "lengthen", "color"])
def test_no_hair_yet(kind):
    with pytest.raises(ToolError, match="no hair yet"):
        Session().do(kind, {"factor": 1.2, "root": [0, 0, 0], "stroke": [[0, 0], [1, 1]], "mode": "replace"})


@pytest.fixture
def fake_build(hair, monkeypatch):
    """The build's compute returns the recorded hair, so replay re-runs only the tools."""
    recorded = _build_op(hair)["outputs"]
    kind = KINDS["build"]
    fake = type(kind)(kind.name, kind.apply, lambda st, p, pr=None: recorded, True)
    monkeypatch.setitem(KINDS, "build", fake)


def test_replay_check_passes_and_fails(hair, fake_build):
    s = _session(hair)
    s.do("cut", CUT)
    s.do("select", SCALP)
    s.do("trim", {"lasso": [[0, 0], [190, 0], [190, 512], [0, 512]], "image_size": SIZE})
    s.do("color", {"root": [0.1, 0.1, 0.1], "tip": [0.9, 0.5, 0.2]})
    s.do("lengthen", {"factor": 1.2})
    doc = s.to_doc()
    reports, _, state = replay(doc)
    assert [r.kind for r in reports] == ["build", "cut", "select", "trim", "color", "lengthen"]
    assert all(r.ok for r in reports), [r.line() for r in reports]
    assert state.strands.equals(s.state.strands)
    changes = [
        (1, "keep", lambda a: a - ((np.arange(len(a)) % 10 == 7) & (a > 0))),  # a tenth of the strands
        (2, "selection", lambda a: ~a),
        (3, "cut_t", lambda a: a * 0.5),
        (4, "colors", lambda a: np.clip(a + 0.05, 0, 1)),
        (5, "points", lambda a: a + np.float32(0.01)),
    ]
    for i, key, change in changes:
        ops = list(doc["operations"])
        out = dict(ops[i]["outputs"])
        out[key] = change(np.array(out[key]))
        ops[i] = {**ops[i], "outputs": out}
        reports, _, _ = replay({**doc, "operations": ops})
        bad = [r for r in reports if not r.ok]
        names = {"colors": "strand colour", "points": "strand distance", "keep": "strands cut differently"}
        name = names.get(key, key)
        assert bad and bad[0].index == i and name in bad[0].line() and "MOVED" in bad[0].line()


def test_edit_after_a_tool_starts_from_the_edited_strands(hair, monkeypatch):
    from hairsketch import pipeline
    from hairsketch.core.sketch import Sketch

    seen = {}

    def fake_update(strands, sketch, **kw):
        seen["strands"] = strands
        raise RuntimeError("stop here")

    monkeypatch.setattr(pipeline, "update_view", fake_update)
    s = _session(hair)
    s.do("cut", CUT)
    sketch = Sketch((512, 512), View(), (np.array([[0.0, 0], [500, 0], [500, 500]]),), ())
    s.do("sketch", {"sketch": sketch.to_dict()})
    with pytest.raises(RuntimeError, match="stop here"):
        s.do("edit", {})
    assert seen["strands"] is s.state.strands and len(seen["strands"].points) < len(hair.points)


# -- the CLI ---------------------------------------------------------------------------
def _json(tmp_path, name, data):
    import json

    p = tmp_path / name
    p.write_text(json.dumps(data))
    return str(p)


def test_cli_edit_strands_file(hair, tmp_path, capsys):
    from hairsketch.cli import main
    from hairsketch.strands.io import save_strands

    src = tmp_path / "hair.data"
    save_strands(src, hair)
    out = tmp_path / "cut.data"
    assert main(["edit", str(src), "cut", "--input", _json(tmp_path, "c.json", CUT), "-o", str(out)]) == 0
    assert "wrote" in capsys.readouterr().out
    direct = cut_strands(load_strands(src), CUT["stroke"], View(), (512, 512))
    assert load_strands(out).equals(direct.strands)
    # a wisp picked with --select, then lengthened
    sel = _json(tmp_path, "s.json", SCALP)
    out2 = tmp_path / "long.data"
    assert main(["edit", str(src), "lengthen", "--select", sel, "--factor", "1.3", "-o", str(out2)]) == 0
    assert load_strands(out2).n_points > hair.n_points


def test_cli_edit_session(hair, tmp_path, capsys):
    from hairsketch.cli import main

    src = tmp_path / "s.hairsession"
    _session(hair).save(src)
    out = tmp_path / "t.hairsession"
    assert main(["edit", str(src), "trim", "--input", _json(tmp_path, "t.json", TRIM), "-o", str(out)]) == 0
    s = Session.load(out)
    assert [op["kind"] for op in s.operations] == ["build", "trim"]
    assert s.state.strands.equals(trim_by_lasso(hair, TRIM["lasso"], View(), (512, 512)).strands)
    scalp = _json(tmp_path, "s.json", SCALP)
    assert main(["edit", str(out), "select", "--input", scalp, "-o", str(out)]) == 0
    assert Session.load(out).state.selection.sum() > 10


@pytest.mark.parametrize(
    "tool, extra, match",
    [
        ("cut", {"stroke": [[0, 5], [30, 5]]}, "crosses no strand"),
        ("select", {"how": "scalp", "lasso": [[0, 500], [10, 500], [10, 510]]}, "no root"),
        ("deform", {"handle": [1, 1], "target": [2, 2], "radius": 5}, "nothing is selected"),
        ("lengthen", {"factor": 0}, "factor"),
        ("color", {"root": [0, 2, 0]}, "out of range"),
        ("cut", {"bogus": 1}, "unknown keys"),
    ],
)
def test_cli_bad_input_is_one_line_and_changes_nothing(hair, tmp_path, capsys, tool, extra, match):
    from hairsketch.cli import main

    src = tmp_path / "s.hairsession"
    _session(hair).save(src)
    before = src.read_bytes()
    out = tmp_path / "o.hairsession"
    inp = _json(tmp_path, "in.json", extra)
    assert main(["edit", str(src), tool, "--input", inp, "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and match in err and err.startswith("hairsketch edit: error:")
    assert not out.exists() and src.read_bytes() == before


def test_cli_no_hair_yet(tmp_path, capsys):
    from hairsketch.cli import main

    src = tmp_path / "empty.hairsession"
    Session().save(src)
    inp = _json(tmp_path, "c.json", CUT)
    assert main(["edit", str(src), "cut", "--input", inp, "-o", str(tmp_path / "o.hairsession")]) == 2
    assert "no hair yet" in capsys.readouterr().err


def test_the_edited_sample_holds_every_tool():
    """samples/sessions/edited.hairsession (replayed with --check by tests/test_replay.py)."""
    path = Path(__file__).resolve().parents[1] / "samples" / "sessions" / "edited.hairsession"
    s = Session.load(path)
    kinds = [op["kind"] for op in s.operations]
    assert kinds[:2] == ["sketch", "build"]
    assert set(kinds) >= {"cut", "trim", "select", "deform", "lengthen", "color"}
    built = strands_from(s.operations[1]["outputs"])
    final = s.state.strands
    assert final.per_vertex_colors and final.counts.min() >= 2 and np.isfinite(final.points).all()
    # the cut and trim made some strands shorter, the lengthen others longer
    assert s.operations[2]["outputs"]["n_cut"] > 50 and s.operations[3]["outputs"]["n_cut"] > 50
    assert final.lengths.max() > built.lengths.max()
