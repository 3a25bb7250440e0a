"""End to end with the shipped weights: build from the front, lengthen the hair from the side."""

from pathlib import Path

import numpy as np
import pytest

from hairsketch.core.bust import Bust
from hairsketch.core.sketch import Sketch
from hairsketch.eval.multiview import longer_from_the_side

SKETCH = Path(__file__).resolve().parents[1] / "samples" / "sketches" / "front_bob.json"


@pytest.fixture(scope="module")
def scenario():
    return longer_from_the_side(Sketch.load(SKETCH), extra=20, roots=4000)


def test_side_sketch_really_lengthens_the_hair_there(scenario):
    r = scenario
    assert r["session"].operations[-1]["kind"] == "edit"
    assert r["side_coverage_before"] < 0.2  # the added region was empty before
    assert r["side_coverage_after"] >= 0.5  # the update fills at least half of it
    assert r["side_bottom_after"] >= r["side_bottom_before"] + 8  # pixels: longer behind the head


def test_front_view_changes_little(scenario):
    # what the front showed is still there, growing the same way; the added length
    # behind the head shows below the old hairline (front_iou, reported, not bounded)
    assert scenario["front_kept"] >= 0.9
    assert scenario["front_angle"] <= 15.0


def test_the_update_keeps_to_the_new_views_outline_and_strokes(scenario):
    """The new view's contour constrains the update as a first build's does (carve, steer, trim):
    no hair shows outside what V2VNet was shown there (the drawn mask, the outline in full),
    and the strands follow the new strokes more closely than without it."""
    import numpy as np

    from hairsketch.core.bust import Bust
    from hairsketch.core.frame import FULL, IMAGE_SIZE
    from hairsketch.core.raster import hair_maps
    from hairsketch.eval.all_views import stroke_angle
    from hairsketch.pipeline import UPDATE_CONTOUR, update_view
    from hairsketch.strands.growth import GrowthConfig

    bust, sketch = Bust.default(), scenario["sketch"]
    view = sketch.view
    sketch_map, drawn = sketch.rasterize(IMAGE_SIZE)
    growth = GrowthConfig(n_roots=4000)
    shown = {}
    for name, contour in (("with", UPDATE_CONTOUR), ("without", None)):
        up = update_view(scenario["before"], sketch, bust, growth=growth, contour=contour)
        maps = hair_maps(up.strands.rotated(view), IMAGE_SIZE, FULL, bust.front_z(view, IMAGE_SIZE))
        outside = maps.mask & ~np.asarray(up.mask, bool)  # up.mask: the drawn mask
        shown[name] = (outside.mean(), stroke_angle(sketch_map, maps.orientation, drawn))
    assert shown["with"][0] <= 0.002 and shown["with"][0] < 0.5 * shown["without"][0]  # 0.0009, 0.011
    assert shown["with"][1] < shown["without"][1] - 2.0  # degrees: 1.6 against 7.9


def test_the_update_keeps_the_colours_the_user_gave_the_hair(scenario):
    """Coloured with a gradient before the side sketch's Update: the regrown hair has it too."""
    from hairsketch.session.session import Session

    s, side_sketch = Session.from_doc(scenario["session"].to_doc()), scenario["sketch"]  # the fixture's stays
    while s.state.view != s.state.field_view or s.state.edited:  # back to the first build
        s.undo()
    root, tip = [0.02, 0.01, 0.005], [0.6, 0.45, 0.2]
    s.do("color", {"root": root, "tip": tip})
    s.do("view", side_sketch.view.to_dict())
    s.do("sketch", {"sketch": side_sketch.to_dict()})
    s.do("edit", {"roots": 4000})
    after = s.state.strands
    assert s.operations[-1]["kind"] == "edit" and after.per_vertex_colors
    np.testing.assert_allclose(after.colors[after.offsets[:-1]], np.repeat([root], len(after), 0), atol=1e-3)
    np.testing.assert_allclose(
        after.colors[after.offsets[1:] - 1], np.repeat([tip], len(after), 0), atol=1e-3
    )


def test_the_update_curls_again_what_the_user_curled(scenario):
    """A field's voxels cannot hold a curl: the strands an Update regrows where the hair was curled
    are curled again, with the same settings; where it was not, they are not."""
    from scipy.spatial import cKDTree

    from hairsketch.eval.all_views import mean_curvature
    from hairsketch.session.session import Session

    s, side_sketch = Session.from_doc(scenario["session"].to_doc()), scenario["sketch"]
    while s.state.view != s.state.field_view or s.state.edited:
        s.undo()
    s.do("select", {"how": "scalp", "lasso": [[0, 0], [256, 0], [256, 512], [0, 512]]})  # a side
    before, sel = s.state.strands, s.state.selection
    s.do("curl", {"radius": 0.006, "period": 0.025})
    s.do("view", side_sketch.view.to_dict())
    s.do("sketch", {"sketch": side_sketch.to_dict()})
    s.do("edit", {"roots": 4000})
    after, plain = s.state.strands, scenario["after"]  # the same Update without the curl
    roots = s.state.carried[0][2]
    curled = cKDTree(roots).query(after.roots)[0] < 1e-7
    assert 0 < curled.sum() < len(after)
    was = sel[cKDTree(before.roots).query(plain.roots)[1]]  # plain's strands nearest a selected root
    part = lambda h, m: mean_curvature(h.subset(np.flatnonzero(m)))  # noqa: E731
    assert part(after, curled) > 5 * part(plain, was)
    np.testing.assert_allclose(part(after, ~curled), part(plain, ~was), rtol=0.15)
    again = Session.from_doc(s.to_doc())  # loading folds the same curls
    np.testing.assert_array_equal(again.state.carried[0][2], roots)


def _cut_bob(scenario):
    """The scenario's front build in a fresh session, cut across above most tips (front view)."""
    from hairsketch.core.frame import View
    from hairsketch.session.session import Session
    from hairsketch.tools.project import project_points

    s = Session.from_doc(scenario["session"].to_doc())
    while s.state.view != s.state.field_view or s.state.edited:
        s.undo()
    line = float(np.percentile(s.state.strands.tips[:, 1], 70))
    stroke = project_points(np.array([[-0.3, line, 0.3], [0.3, line, 0.3]]), View(), (512, 512))[0]
    s.do("cut", {"stroke": stroke.tolist()})
    return s, line


def test_the_update_keeps_a_cut_and_lets_its_own_sketch_win(scenario):
    """Cut across, then updated from the side with the cut hair's own outline: the cut holds
    (without doing it again the hair grew back 93% as long below the line); with the side's back
    lengthened, the hair grows there, down past the line."""
    from hairsketch.core.frame import View
    from hairsketch.eval.all_views import ViewImages
    from hairsketch.eval.multiview import lengthened_sketch

    below = lambda h, y: float((h.points[:, 1] < y - 0.005).mean())  # noqa: E731
    side = View(90.0)
    for extra in (0, 20):
        s, line = _cut_bob(scenario)
        cut = s.state.strands
        silhouette = np.asarray(ViewImages(cut, Bust.default(), side).maps.mask)
        s.do("view", side.to_dict())
        s.do("sketch", {"sketch": lengthened_sketch(silhouette, side, extra).to_dict()})
        s.do("edit", {"roots": 4000})
        after = s.state.strands
        assert [k for k, _, _ in s.state.carried] == ["cut"]
        if extra == 0:
            assert below(after, line) < 2 * below(cut, line) + 0.005, (below(cut, line), below(after, line))
        else:  # the back, lengthened by 20 px (of 128) from the side, reaches far below the line
            back = after.tips[:, 2] < np.median(after.roots[:, 2])
            assert np.percentile(after.tips[back, 1], 10) < line - 0.05


def _shown(strands, view, bust):
    from hairsketch.core.frame import FULL, IMAGE_SIZE
    from hairsketch.core.raster import hair_maps

    return np.asarray(hair_maps(strands.rotated(view), IMAGE_SIZE, FULL, bust.front_z(view, IMAGE_SIZE)).mask)


def test_the_views_mask_is_the_hairs_outline_in_full_and_add_only_joins_it(scenario):
    """A side mask that leaves out the lowest 30% of the hair there: in full (the default) that
    hair goes, but for the few pixels of hair at the nape that the trim keeps by its roots
    (``ContourConfig.scalp_keep``); ``outline="add"`` (sessions recorded before the key) joins
    the mask to the current silhouette and keeps most of it. A sketch with strokes and no mask
    keeps the current outline."""
    from hairsketch.core.frame import IMAGE_SIZE
    from hairsketch.core.sketch import mask_to_polygons
    from hairsketch.pipeline import BuildError, hair_outline, update_view
    from hairsketch.strands.growth import GrowthConfig

    bust, before, view = Bust.default(), scenario["before"], scenario["sketch"].view
    outline = hair_outline(before, view, bust)
    rows = np.flatnonzero(outline.any(1))
    cut = int(rows.min() + 0.7 * (rows.max() - rows.min()))
    upper = outline & (np.arange(IMAGE_SIZE)[:, None] < cut)
    lower = outline & ~upper
    sketch = Sketch((IMAGE_SIZE, IMAGE_SIZE), view, mask_to_polygons(upper))
    growth = GrowthConfig(n_roots=4000)
    left = {}
    for outline_kind in ("full", "add"):
        up = update_view(before, sketch, bust, growth=growth, outline=outline_kind)
        left[outline_kind] = (_shown(up.strands, view, bust) & lower).sum() / lower.sum()
    assert left["full"] <= 0.25 and left["add"] >= 0.45 and left["add"] > 3 * left["full"], left  # 0.16, 0.68
    strokes_only = Sketch((IMAGE_SIZE, IMAGE_SIZE), view, (), scenario["sketch"].strokes)
    up = update_view(before, strokes_only, bust, growth=growth)
    assert np.array_equal(up.mask, up.kept_mask) and np.array_equal(up.drawn_mask, up.kept_mask)
    after = _shown(up.strands, view, bust)
    assert (after & outline).sum() / (after | outline).sum() >= 0.8
    with pytest.raises(BuildError, match="outline is one of full, add"):
        update_view(before, sketch, bust, growth=growth, outline="replace")


def test_a_session_with_an_update_in_full_saves_and_replays_as_it_was(scenario, tmp_path):
    """The scenario's session (its ``edit`` records ``outline: "full"``) round-trips through a
    ``.hairsession`` file and replays within tolerance, the edit recomputed in full."""
    from hairsketch.session.fileformat import load_session
    from hairsketch.session.replay import replay

    path = tmp_path / "side.hairsession"
    scenario["session"].save(path)
    doc = load_session(path)
    assert doc["operations"][-1]["kind"] == "edit" and doc["operations"][-1]["params"]["outline"] == "full"
    reports, _, _ = replay(doc)
    assert [r.ok for r in reports] == [True] * len(doc["operations"]), [r.line() for r in reports]
