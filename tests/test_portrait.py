"""Portrait import: alignment, Gabor orientation, sign, mask, bad input, the session operation."""

import io
import struct
import zlib

import numpy as np
import pytest

pytest.importorskip("dlib")
pytest.importorskip("cv2")
skimage_data = pytest.importorskip("skimage.data")

from hairsketch.core.frame import View  # noqa: E402
from hairsketch.tools.portrait import PortraitError  # noqa: E402
from hairsketch.tools.portrait.align import align_photo, bust_landmarks_px, detect_face  # noqa: E402
from hairsketch.tools.portrait.build import WORK_SIZE, portrait_maps  # noqa: E402
from hairsketch.tools.portrait.image import MAX_PIXELS, read_photo  # noqa: E402
from hairsketch.tools.portrait.orientation import crown_point, gabor_orientation, propagate_sign  # noqa: E402


def _png(a: np.ndarray) -> bytes:
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(a).save(buf, format="PNG")
    return buf.getvalue()


def _similarity(scale, degrees, shift):
    a = np.radians(degrees)
    return np.column_stack([scale * np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]), shift])


def _warp(image, m, size):
    import cv2

    sh = np.array([[1, 0, 0.5], [0, 1, 0.5], [0, 0, 1.0]])
    mc = (np.linalg.inv(sh) @ np.vstack([m, [0, 0, 1]]) @ sh)[:2]
    return cv2.warpAffine(image, mc, size, borderMode=cv2.BORDER_REPLICATE)


@pytest.fixture(scope="module")
def bust_photo():
    from hairsketch.core.bust import Bust
    from hairsketch.core.render import RenderConfig, render

    cfg = RenderConfig(size=512, supersample=1, bust_color=(0.6, 0.42, 0.32), background=(0.25, 0.3, 0.35))
    return render(None, Bust.default(), View(), cfg)


@pytest.fixture(scope="module")
def astronaut():
    return portrait_maps(skimage_data.astronaut())


@pytest.mark.parametrize("scale, degrees", [(0.9, -10.0), (1.6, 3.0)])
def test_alignment_recovers_a_known_similarity(bust_photo, scale, degrees):
    m = _similarity(scale, degrees, [60.0, 40.0])
    side = int(700 * scale) + 100
    photo = _warp(bust_photo, m, (side, side))
    face = detect_face(photo)
    al = align_photo(face, photo=photo)
    inv = np.linalg.inv(np.vstack([al.matrix_for(WORK_SIZE), [0, 0, 1]]))[:2]
    head = np.vstack([bust_landmarks_px(size=WORK_SIZE), [[261.0, 60.0]]])  # landmarks and the head top
    got = head @ inv[:, :2].T + inv[:, 2]
    want = head @ m[:, :2].T + m[:, 2]
    assert np.linalg.norm(got - want, axis=1).max() < 2.0


@pytest.mark.parametrize("degrees", [0.0, 30.0, 77.0, 135.0])
def test_gabor_orientation_of_stripes(degrees):
    t = np.radians(degrees)
    v, u = np.mgrid[0:160, 0:160] + 0.5
    img = 0.5 + 0.4 * np.sin(2 * np.pi * (-u * np.sin(t) + v * np.cos(t)) / 4.5)
    img += np.random.default_rng(0).normal(0, 0.1, img.shape)
    angle, conf = gabor_orientation(img.astype(np.float32))
    err = np.degrees(np.abs(((angle - t + np.pi / 2) % np.pi) - np.pi / 2))[16:-16, 16:-16]
    assert err.mean() < 5.0
    assert np.median(conf) > 0.3


def test_sign_propagation_on_rendered_hair():
    from hairsketch.core.bust import Bust
    from hairsketch.core.raster import hair_maps
    from hairsketch.strands.styles import generate_style
    from hairsketch.strands.styles.held_out import held_out_styles

    family, seed = next(s for s in held_out_styles(17) if s[0] == "shoulder_straight")
    strands, _ = generate_style(family, seed, 800, 40)
    true = hair_maps(strands, 128, occluder_z=Bust.default().front_z(View(), 128))
    mask = np.asarray(true.mask)
    du, dv = true.orientation[0], -true.orientation[1]  # world y up -> image v down
    flip = np.random.default_rng(1).random(mask.shape) < 0.5
    angle = np.arctan2(np.where(flip, -dv, dv), np.where(flip, -du, du)) % np.pi  # undirected
    got = propagate_sign(angle, np.ones(mask.shape), mask, crown_point(View(), 128))
    agree = (got[0] * du + got[1] * dv)[mask] > 0
    assert agree.mean() >= 0.9


def test_astronaut_face_and_mask_on_her_head(astronaut):
    m = astronaut
    assert m.face is not None and m.face.count >= 1
    l, t, r, b = m.face.box
    assert 160 < l < 190 and 60 < t < 95 and 250 < r < 285 and 150 < b < 185  # her face in the photo
    fl, ft, fr, fb = m.face_box_frame / (WORK_SIZE / 128)
    ys, xs = np.nonzero(m.mask)
    assert 200 < m.mask.sum() < 3000
    w = fr - fl
    on_head = (xs > fl - 0.6 * w) & (xs < fr + 0.6 * w) & (ys > ft - 0.9 * w) & (ys < fb)
    assert on_head.mean() > 0.95
    assert m.mask[int(ft - 0.15 * w), int((fl + fr) / 2)]  # hair above her forehead
    assert not m.mask[int((ft + fb) / 2), int((fl + fr) / 2)]  # not her face


def test_several_faces_take_the_largest():
    import cv2

    a = skimage_data.astronaut()
    big = cv2.resize(a, (717, 717))[0:400, 128:528]  # her face 1.4 times larger
    photo = np.ascontiguousarray(np.concatenate([a[0:400, 20:420], big], axis=1))
    face = detect_face(photo)
    assert face.count == 2 and "2 faces found; using the largest" in face.note
    assert face.box[0] > 400  # the big one, on the right


def test_hand_adjustment_composes():
    from hairsketch.tools.portrait.align import Alignment, adjust

    al = Alignment(_similarity(0.3, 5.0, [10.0, 20.0]))
    moved = adjust(al, move=(3.0, -2.0))
    p = np.array([[100.0, 50.0]])
    assert np.allclose(moved.apply(p) - al.apply(p), [[3.0, -2.0]])
    turned = adjust(al, scale=2.0, rotate=90.0, about=(64.0, 64.0))
    assert turned.scale == pytest.approx(0.6) and turned.angle == pytest.approx(95.0)
    with pytest.raises(PortraitError, match="positive"):
        adjust(al, scale=0.0)


def test_not_an_image():
    with pytest.raises(PortraitError, match="not an image"):
        read_photo(b"this is not a photo")


def test_one_pixel_image():
    with pytest.raises(PortraitError, match="at least"):
        read_photo(_png(np.zeros((1, 1, 3), np.uint8)))


def test_huge_image_is_refused_unread():
    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    ihdr = struct.pack(">IIBBBBB", 20000, 20000, 8, 2, 0, 0, 0)
    png = (
        b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"")) + chunk(b"IEND", b"")
    )
    assert 20000 * 20000 > MAX_PIXELS
    with pytest.raises(PortraitError, match="megapixels"):
        read_photo(png)


def test_large_image_is_downscaled():
    from hairsketch.tools.portrait.image import WORK_SIDE

    rgb = read_photo(_png(np.zeros((900, 3000, 3), np.uint8)))
    assert rgb.shape == (WORK_SIDE * 900 // 3000, WORK_SIDE, 3)


def test_grey_and_alpha_images_work():
    grey = skimage_data.astronaut().mean(2).astype(np.uint8)
    assert read_photo(_png(grey)).shape == (512, 512, 3)
    assert detect_face(read_photo(_png(grey))).count >= 1
    rgba = np.dstack([skimage_data.astronaut(), np.full((512, 512), 255, np.uint8)])
    rgba[:10, :10, 3] = 0
    rgb = read_photo(_png(rgba))
    assert rgb.shape == (512, 512, 3) and (rgb[:10, :10] == 255).all()


def test_no_face():
    noise = np.random.default_rng(0).integers(0, 255, (200, 200, 3), dtype=np.uint8)
    with pytest.raises(PortraitError, match="no face found.*by hand"):
        portrait_maps(_png(noise))


def test_face_at_the_edge():
    crop = skimage_data.astronaut()[:, 200:]  # her face cut by the left edge
    try:
        m = portrait_maps(crop)
    except PortraitError as e:
        assert "no face" in str(e)
    else:
        assert m.mask.shape == (128, 128)


def test_missing_extra_names_it(monkeypatch):
    import importlib

    from hairsketch.tools.portrait import require

    real = importlib.import_module

    def fake(name, *a, **k):
        if name == "cv2":
            raise ImportError("no cv2")
        return real(name, *a, **k)

    monkeypatch.setattr(importlib, "import_module", fake)
    with pytest.raises(PortraitError, match="'portrait' extra"):
        require("cv2")


def test_portrait_operation_round_trips_and_replays(tmp_path, capsys):
    from hairsketch.cli import main
    from hairsketch.session.fileformat import load_session
    from hairsketch.session.session import Session

    image = _png(skimage_data.astronaut())
    s = Session()
    s.do("portrait", {"image": image, "view": View().to_dict()})
    assert s.state.portrait is not None and s.state.sketch is not None and not s.state.sketch.strokes
    s.do("build", {"roots": 200})
    assert len(s.state.strands) >= 1 and not s.state.edited
    s.undo()
    s.undo()
    assert s.state.portrait is None and s.state.sketch is None
    s.redo()
    s.redo()
    path = tmp_path / "p.hairsession"
    s.save(path)
    doc = load_session(path)
    assert doc["operations"][0]["params"]["image"] == image
    assert doc["operations"][0]["outputs"]["mask"].sum() == s.state.portrait["mask"].sum() > 0
    assert main(["replay", str(path), "--check"]) == 0  # recomputes both and compares every output
    assert "regression" not in capsys.readouterr().err


def test_build_portrait_cli(tmp_path):
    from hairsketch.cli import main
    from hairsketch.strands.io import load_strands

    photo = tmp_path / "astronaut.png"
    photo.write_bytes(_png(skimage_data.astronaut()))
    out = tmp_path / "hair.obj"
    assert main(["build", "--portrait", str(photo), "-o", str(out), "--roots", "200"]) == 0
    assert len(load_strands(out)) >= 1
    bad = tmp_path / "bad.jpg"
    bad.write_bytes(b"nope")
    assert main(["build", "--portrait", str(bad), "-o", str(out)]) == 2


@pytest.fixture(scope="module")
def side_photo():
    """A side 'photo' of a held-out style: its render in View(90) at 512 px, so the alignment
    (photo px -> 128 px frame) is exactly a quarter; and the style's true maps there."""
    from hairsketch.core.bust import Bust
    from hairsketch.core.raster import hair_maps
    from hairsketch.core.render import RenderConfig, render
    from hairsketch.strands.styles import generate_style
    from hairsketch.strands.styles.held_out import HELD_OUT_SEED

    bust, side = Bust.default(), View(90.0)
    strands, _ = generate_style("shoulder_straight", HELD_OUT_SEED, 3000, 100, bust)
    cfg = RenderConfig(size=512, supersample=1, bust_color=(0.6, 0.42, 0.32), background=(0.25, 0.3, 0.35))
    truth = hair_maps(strands.rotated(side), size=128, occluder_z=bust.front_z(side, 128))
    return _png(render(strands, bust, side, cfg)), np.asarray(truth.mask), np.asarray(truth.orientation)


def test_side_photo_update_uses_its_map_undoes_and_replays(side_photo, tmp_path, capsys):
    """A photo placed in a second view: Update there feeds V2VNet the photo's map (the strokes'
    tangents on their pixels, the mask as edited), not S2ONet's; undo is exact; replay --check."""
    from hairsketch.cli import main
    from hairsketch.core.sketch import Sketch
    from hairsketch.session.session import Session
    from hairsketch.tools.portrait.build import map_with_strokes, orientation_on_mask

    image, true_mask, true_ori = side_photo
    side = View(90.0)
    from pathlib import Path

    front_sketch = Sketch.load(Path(__file__).parent.parent / "samples" / "sketches" / "front_bob.json")
    s = Session()
    s.do("sketch", {"sketch": front_sketch.to_dict()})
    s.do("build", {"roots": 200})
    front = s.state
    s.do("view", side.to_dict())
    quarter = [[0.25, 0.0, 0.0], [0.0, 0.25, 0.0]]
    s.do("portrait", {"image": image, "view": side.to_dict(), "alignment": quarter})
    st = s.state
    assert st.view == side and st.portrait is not None and [v for v, _ in st.portraits] == [side]
    np.testing.assert_array_equal(st.portrait["alignment"], quarter)
    mask = st.sketch.rasterize()[1]
    iou = (mask & true_mask).sum() / (mask | true_mask).sum()
    assert iou > 0.75, iou  # seeded from the bust's face in the view (no face found in profile)
    both = mask & true_mask & (np.abs(st.portrait["orientation"]).sum(0) > 0)
    agree = ((st.portrait["orientation"] * true_ori).sum(0)[both] > 0).mean()
    assert agree > 0.85, agree  # root to tip on the side view

    s.do("edit", {"roots": 200})
    out = s.operations[-1]["outputs"]
    np.testing.assert_array_equal(out["orientation"][:, mask], st.portrait["orientation"][:, mask])
    assert s.state.edited and len(s.state.strands) > 50
    after_photo = s.state

    # a stroke and a smaller mask: the stroke's tangents on its pixels, the photo's map again on the rest
    sk = st.sketch.scaled_to(128)
    keep = [p for p in sk.mask if p[:, 1].max() <= 60]  # drop the cells below row 60
    stroke = np.array([[50.0, 20.0], [51.0, 35.0], [52.0, 55.0]])
    s.do("sketch", {"sketch": Sketch((128, 128), side, tuple(keep), (stroke,)).to_dict()})
    s.do("edit", {"roots": 200})
    sketch_map, small = s.state.sketch.rasterize()
    assert 0 < small.sum() < mask.sum()
    photo = orientation_on_mask(st.portrait, small, side)
    assert not np.array_equal(photo[:, small], st.portrait["orientation"][:, small])  # recomputed
    expect = map_with_strokes(photo, sketch_map, small)
    got = s.operations[-1]["outputs"]["orientation"]
    np.testing.assert_array_equal(got[:, small], expect[:, small])
    drawn = (np.abs(sketch_map).sum(0) > 0) & small
    assert drawn.sum() > 10 and np.array_equal(got[:, drawn], sketch_map[:, drawn])

    for _ in range(2):
        s.undo()
    assert s.state.strands is after_photo.strands
    for _ in range(3):
        s.undo()
    assert s.state.portrait is None and s.state.view == View()  # the front build's state again
    np.testing.assert_array_equal(s.state.strands.points, front.strands.points)
    for _ in range(5):
        s.redo()
    path = tmp_path / "side.hairsession"
    s.save(path)
    assert main(["replay", str(path), "--check"]) == 0
    assert "regression" not in capsys.readouterr().err


def test_strokes_sign_the_photo_map_near_them():
    """Hair pulled up: the crown rule's sign is wrong; a stroke fixes it within its reach only."""
    from hairsketch.core.sketch import draw_strokes
    from hairsketch.tools.portrait.build import map_with_strokes
    from hairsketch.tools.portrait.orientation import STROKE_SIGN_RADIUS, sign_from_strokes

    ori = np.zeros((2, 128, 128), np.float32)
    ori[1] = -1.0  # the rule said: down
    mask = np.zeros((128, 128), bool)
    mask[28:100, 10:120] = True
    stroke = np.array([[30.5, 90.0], [30.5, 30.0]])  # the user: up
    sm = draw_strokes([stroke], (128, 128))
    out = sign_from_strokes(ori, sm, mask)
    d = np.abs(np.arange(128) + 0.5 - 30.5)  # distance of each column from the stroke
    near = d <= STROKE_SIGN_RADIUS - 1
    far = d > STROKE_SIGN_RADIUS + 1
    assert (out[1, 50][near] == 1.0).all() and (out[1, 50][far & (np.arange(128) >= 10)] == -1.0).all()
    assert out[1, 24, 30] == -1.0 and out[1, 24, 30:].sum() == -98  # off the mask, near: untouched
    np.testing.assert_array_equal(sign_from_strokes(ori, np.zeros_like(sm), mask), ori)  # no strokes
    both = map_with_strokes(ori, sm, mask)
    on = np.abs(sm).sum(0) > 0
    np.testing.assert_array_equal(both[:, on], sm[:, on])
