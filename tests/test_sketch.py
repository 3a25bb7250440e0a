"""Sketch: the sketch.json file, its validation, and rasterization to the network input."""

import json

import numpy as np
import pytest

from hairsketch.core.frame import IMAGE_SIZE, View
from hairsketch.core.sketch import (
    MAX_POINTS,
    Sketch,
    SketchError,
    draw_strokes,
    fill_polygons,
    mask_to_polygons,
)

SQUARE = np.array([[2.0, 2.0], [6.0, 2.0], [6.0, 6.0], [2.0, 6.0]])


def _sample() -> Sketch:
    rng = np.random.default_rng(0)
    mask = (rng.random((5, 2)) * 512, SQUARE * 10.0)
    strokes = tuple(rng.random((n, 2)) * 512 for n in (2, 7, 31))
    return Sketch((512, 384), View(30.0, -10.5, 0.25), mask, strokes)


def _doc(**changes) -> dict:
    d = _sample().to_dict()
    d.update(changes)
    return d


# -- file -----------------------------------------------------------------------
def test_json_round_trip_is_exact(tmp_path):
    s = _sample()
    assert Sketch.from_json(s.to_json()).equals(s)
    path = tmp_path / "a.sketch.json"
    s.save(path)
    back = Sketch.load(path)
    assert back.equals(s)
    assert back.image_size == (512, 384) and back.view == View(30.0, -10.5, 0.25)
    assert all(np.array_equal(a, b) for a, b in zip(back.strokes, s.strokes, strict=True))
    d = json.loads(path.read_text())
    assert d["format"] == "hairsketch.sketch" and d["version"] == 1
    assert set(d) == {"format", "version", "image_size", "view", "mask", "strokes"}


def test_save_is_atomic_and_overwrites(tmp_path):
    path = tmp_path / "s.json"
    path.write_text("old")
    _sample().save(path)
    assert Sketch.load(path).equals(_sample())
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.json"]  # no temporary left behind


def test_arrays_are_read_only_float64():
    s = Sketch((8, 8), mask=[SQUARE.tolist()], strokes=[[[0, 0], [1, 1]]])
    assert s.mask[0].dtype == np.float64 and not s.mask[0].flags.writeable
    assert isinstance(s.strokes, tuple) and s.strokes[0].shape == (2, 2)
    assert not s.equals(s.with_strokes([]))


BAD_DOCS = [
    (_doc(format="other"), "format"),
    (_doc(version=2), "newer hairsketch"),
    (_doc(version=0), "unsupported sketch version"),
    (_doc(version="1"), "unsupported sketch version"),
    (_doc(extra=1), "unknown keys ['extra']"),
    ({k: v for k, v in _doc().items() if k != "strokes"}, "missing keys ['strokes']"),
    (_doc(image_size=[128]), "image_size"),
    (_doc(image_size=[128, 0]), "image_size"),
    (_doc(image_size=[128.0, 128]), "image_size"),
    (_doc(image_size=[True, 128]), "image_size"),
    (_doc(view={"yaw": "x"}), "view"),
    (_doc(mask=[[[0, 0], [1, 1]]]), "mask[0] has 2 point(s)"),
    (_doc(strokes=[[[0, 0]]]), "strokes[0] has 1 point(s)"),
    (_doc(strokes=[[[0, 0], [1, "a"]]]), "strokes[0][1] is not two finite numbers"),
    (_doc(strokes=[[[0, 0], [1, 2, 3]]]), "strokes[0][1] is not two finite numbers"),
    (_doc(strokes=[[[0, 0], [True, 2]]]), "strokes[0][1] is not two finite numbers"),
    (_doc(mask=[[[0, 0], [1, 0], [float("nan"), 1]]]), "mask[0][2] is not two finite numbers"),
    (_doc(strokes=[[[0, 0], [1e6, 2]]]), "absurdly far outside"),
    (_doc(strokes=[[[0, 0], [-2049, 2]]]), "absurdly far outside"),
    (_doc(strokes={"a": 1}), "strokes must be a list"),
    (_doc(strokes=[[[0.5, 0.5]] * (MAX_POINTS + 1)]), "limit"),
    ([1, 2], "not a JSON object"),
]


@pytest.mark.parametrize("doc, message", BAD_DOCS)
def test_malformed_file_names_file_and_problem(tmp_path, doc, message):
    path = tmp_path / "bad.sketch.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(SketchError) as e:
        Sketch.load(path)
    assert message in str(e.value)
    assert "bad.sketch.json" in str(e.value)


@pytest.mark.parametrize(
    "raw, message",
    [(b"{not json", "not valid JSON"), (b"\xff\xfe\x00", "not UTF-8"), (b"", "not valid JSON")],
)
def test_not_json_is_rejected(tmp_path, raw, message):
    path = tmp_path / "x.json"
    path.write_bytes(raw)
    with pytest.raises(SketchError, match=message) as e:
        Sketch.load(path)
    assert "x.json" in str(e.value)


def test_missing_file_is_a_sketch_error(tmp_path):
    with pytest.raises(SketchError, match="cannot read"):
        Sketch.load(tmp_path / "nope.json")


def test_sketch_error_is_a_value_error():
    with pytest.raises(ValueError):
        Sketch.from_json("[]")


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"image_size": (0, 5)}, "image_size"),
        ({"mask": [np.zeros((2, 2))]}, "mask[0] has 2 point(s)"),
        ({"strokes": [np.zeros((3, 3))]}, "shape (n, 2)"),
        ({"strokes": [np.array([[0.0, 0.0], [np.inf, 0.0]])]}, "strokes[0][1] is not two finite"),
        ({"strokes": np.zeros((2, 2, 2))}, "sequence"),
        ({"view": (0, 0, 0)}, "View"),
    ],
)
def test_constructor_validates(kwargs, message):
    args = {"image_size": (16, 16), **kwargs}
    with pytest.raises(SketchError) as e:
        Sketch(**args)
    assert message in str(e.value)


# -- mask -------------------------------------------------------------------------
def _pixels(mask):
    r, c = np.nonzero(mask)
    return set(zip(c.tolist(), r.tolist(), strict=True))


def test_square_polygon_fills_its_pixel_centres():
    m = fill_polygons([SQUARE], (8, 8))
    assert _pixels(m) == {(c, r) for c in range(2, 6) for r in range(2, 6)}
    # orientation of the polygon does not matter
    assert np.array_equal(fill_polygons([SQUARE[::-1]], (8, 8)), m)


def test_polygon_partly_outside_is_clipped():
    m = fill_polygons([SQUARE - 4.0], (8, 8))
    assert _pixels(m) == {(c, r) for c in range(0, 2) for r in range(0, 2)}


def test_disjoint_and_overlapping_polygons_union():
    other = SQUARE + [10.0, 4.0]
    m = fill_polygons([SQUARE, other], (12, 16))
    expect = {(c, r) for c in range(2, 6) for r in range(2, 6)} | {
        (c, r) for c in range(12, 16) for r in range(6, 10)
    }
    assert _pixels(m) == expect
    # overlapping polygons are OR'ed, not XOR'ed
    m2 = fill_polygons([SQUARE, SQUARE + 1.0], (8, 8))
    assert _pixels(m2) == {(c, r) for c in range(2, 6) for r in range(2, 6)} | {
        (c, r) for c in range(3, 7) for r in range(3, 7)
    }


def test_overlapping_loops_of_opposite_turns_union_and_many_small_ones_fill_alike():
    """All loops are filled in one pass (each turned the same way first): two overlapping squares
    drawn clockwise and anticlockwise keep their overlap, and a mask painted as many small
    quads (a brush) fills exactly as each quad filled alone."""
    cw, ccw = SQUARE, (SQUARE + 1.0)[::-1]
    m = fill_polygons([cw, ccw], (8, 8))
    assert np.array_equal(m, fill_polygons([cw], (8, 8)) | fill_polygons([ccw], (8, 8)))
    assert m[3:6, 3:6].all()  # the overlap
    rng = np.random.default_rng(4)
    quads = [c + rng.uniform(-3, 3, (4, 2)) for c in rng.uniform(4, 60, (60, 2))]  # some self-crossing
    alone = np.zeros((64, 64), bool)
    for q in quads:
        alone |= fill_polygons([q], (64, 64))
    assert np.array_equal(fill_polygons(quads, (64, 64)), alone)


def test_concave_polygon():
    # a U shape: 0..9 wide, 0..9 tall, a notch x in (3, 6), y < 6
    u = np.array([[0, 0], [3, 0], [3, 6], [6, 6], [6, 0], [9, 0], [9, 9], [0, 9]], float)
    m = fill_polygons([u], (10, 10))
    expect = {(c, r) for c in range(9) for r in range(9) if not (3 <= c < 6 and r < 6)}
    assert _pixels(m) == expect


def test_a_polygon_is_the_union_of_its_loops_never_even_odd():
    # the outer square, then the inner square, joined by a zero-width bridge: even-odd would
    # cut a hole; the union of the two loops keeps all of the outer square (holes come from
    # the eraser, which subtracts)
    ring = np.array([[0, 0], [8, 0], [8, 8], [0, 8], [0, 0], [2, 2], [2, 6], [6, 6], [6, 2], [2, 2]], float)
    m = fill_polygons([ring], (8, 8))
    assert m.sum() == 64


def test_mask_to_polygons_is_exact():
    mask = np.random.default_rng(1).random((20, 30)) > 0.5
    assert np.array_equal(fill_polygons(mask_to_polygons(mask), mask.shape), mask)
    assert mask_to_polygons(np.zeros((4, 4), bool)) == ()


# -- strokes --------------------------------------------------------------------------
def test_horizontal_stroke_left_to_right_is_plus_x():
    sm = draw_strokes([np.array([[1.2, 4.5], [9.7, 4.5]])], (8, 12))
    assert sm.dtype == np.float32 and sm.shape == (2, 8, 12)
    on = np.abs(sm).sum(0) > 0
    assert _pixels(on) == {(c, 4) for c in range(1, 10)}
    assert np.all(sm[0][on] == 1.0) and np.all(sm[1][on] == 0.0)


def test_downward_stroke_is_minus_y():
    sm = draw_strokes([np.array([[3.5, 0.5], [3.5, 7.2]])], (8, 8))
    on = np.abs(sm).sum(0) > 0
    assert _pixels(on) == {(3, r) for r in range(8)}
    assert np.all(sm[1][on] == -1.0) and np.all(sm[0][on] == 0.0)
    up = draw_strokes([np.array([[3.5, 7.2], [3.5, 0.5]])], (8, 8))
    assert np.all(up[1][on] == 1.0)


def test_diagonal_stroke_is_unit_one_pixel_wide_and_connected():
    sm = draw_strokes([np.array([[0.3, 0.1], [30.0, 11.0]])], (16, 32))
    on = np.abs(sm).sum(0) > 0
    norms = np.hypot(sm[0], sm[1])[on]
    assert np.allclose(norms, 1.0)
    t = np.array([29.7, -10.9]) / np.hypot(29.7, 10.9)
    assert np.allclose(sm[0][on], t[0]) and np.allclose(sm[1][on], t[1])
    # about one pixel per column (a thin line), and every column it crosses is hit
    cols = np.nonzero(on.any(0))[0]
    assert cols.min() == 0 and cols.max() == 30 and len(cols) == 31  # u = 30.0 is in column 30
    assert on.sum() <= 31 + 12


def test_later_stroke_wins_and_components_in_range():
    a = np.array([[0.5, 4.5], [7.5, 4.5]])
    b = np.array([[4.5, 0.5], [4.5, 7.5]])
    sm = draw_strokes([a, b], (8, 8))
    assert tuple(sm[:, 4, 4]) == (0.0, -1.0)
    sm2 = draw_strokes([b, a], (8, 8))
    assert tuple(sm2[:, 4, 4]) == (1.0, 0.0)
    assert np.abs(sm).max() <= 1.0


def test_strokes_off_image_and_degenerate_draw_nothing_there():
    sm = draw_strokes([np.array([[-50.0, -50.0], [-10.0, -3.0]]), np.array([[2.0, 2.0], [2.0, 2.0]])], (8, 8))
    assert not sm.any()
    sm = draw_strokes([np.array([[-100.0, 3.5], [100.0, 3.5]])], (8, 8))
    assert _pixels(np.abs(sm).sum(0) > 0) == {(c, 3) for c in range(8)}
    assert not draw_strokes([], (4, 4)).any()


def test_rasterize_scales_to_network_size():
    big = Sketch(
        (512, 512),
        mask=(np.array([[100.0, 80.0], [420.0, 120.0], [380.0, 460.0], [60.0, 300.0]]),),
        strokes=(np.array([[100.0, 100.0], [100.0, 400.0]]),),
    )
    sm, m = big.rasterize()
    assert sm.shape == (2, IMAGE_SIZE, IMAGE_SIZE) and m.shape == (IMAGE_SIZE, IMAGE_SIZE) and m.dtype == bool
    _, m512 = big.rasterize(512)
    poly = big.mask[0]
    x, y = poly[:, 0], poly[:, 1]
    area = 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))
    assert abs(m512.sum() - area) / area < 0.01
    assert abs(m.sum() * 16 - area) / area < 0.03
    assert big.scaled_to(128).scaled_to(512).equals(big)
    on = np.abs(sm).sum(0) > 0
    assert _pixels(on) == {(25, r) for r in range(25, 101)}  # v = 100.0 lies in row 100
    assert np.all(sm[1][on] == -1.0)


def test_scaled_to_non_square_and_identity():
    s = Sketch((200, 100), strokes=(np.array([[10.0, 10.0], [20.0, 50.0]]),))
    t = s.scaled_to((100, 100))
    assert t.image_size == (100, 100)
    assert np.array_equal(t.strokes[0], [[5.0, 10.0], [10.0, 50.0]])
    assert s.scaled_to((200, 100)) is s
    with pytest.raises(SketchError):
        s.scaled_to(0)


def test_long_lassos_fill_by_the_nonzero_rule_and_lose_no_area():
    from hairsketch.core.sketch import MAX_LOOP_POINTS, fill_polygons

    n = 2 * MAX_LOOP_POINTS  # past the loop walk: the nonzero rule
    t = np.linspace(0, 2.4 * np.pi, n, endpoint=False)  # a circle drawn 1.2 times round
    over = np.stack([64 + 40 * np.cos(t), 64 + 40 * np.sin(t)], 1)
    once = over[: int(n / 1.2)]
    np.testing.assert_array_equal(fill_polygons([over], (128, 128)), fill_polygons([once], (128, 128)))
    s = np.linspace(0, 2 * np.pi, n, endpoint=False)  # a figure eight: both lobes are kept
    eight = np.stack([64 + 50 * np.sin(s), 64 + 25 * np.sin(2 * s)], 1)
    filled = fill_polygons([eight], (128, 128))
    assert filled[64, 40] and filled[64, 88] and not filled[20, 64]
