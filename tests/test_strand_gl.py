"""The orbit camera (pure numpy), the GPU strand renderer (EGL, skipped visibly without it) and the viewer."""

import shutil
import subprocess
import sys

import numpy as np
import pytest

from hairsketch.app.camera import OrbitCamera, gl_bytes
from hairsketch.app.viewer import OrbitControl, load_for_view
from hairsketch.core.strands import Strands

# -- camera, no GL -----------------------------------------------------------------------


def test_default_camera_looks_at_the_face_from_the_front():
    cam = OrbitCamera()
    assert cam.eye[2] > cam.target[2] + 1.0
    assert np.allclose(cam.forward, [0, 0, -1])
    target_eye = cam.view_matrix() @ np.array([*cam.target, 1.0])
    assert np.allclose(target_eye[:3], [0, 0, -cam.distance], atol=1e-5)
    px = cam.project([cam.target, np.add(cam.target, (0.1, 0.1, 0))], (200, 100))
    assert np.allclose(px[0, :2], [100, 50], atol=1e-4)
    assert px[1, 0] > 100 and px[1, 1] < 50  # +x is right, +y is up (smaller row)
    assert -1 < px[0, 2] < 1


def test_orbit_zoom_pan():
    cam = OrbitCamera()
    side = cam.orbit(90, 0)
    assert side.eye[0] > cam.target[0] + 1.0 and abs(side.eye[2]) < 1e-6
    assert cam.orbit(0, 500).pitch == 89.0
    assert cam.orbit(270, 0).yaw == pytest.approx(-90.0)
    assert cam.zoom(2.0).distance == pytest.approx(cam.distance / 2)
    moved = cam.pan(0.1, 0.0)
    assert np.allclose(np.subtract(moved.target, cam.target), [-0.1 * cam.visible_height(), 0, 0], atol=1e-6)
    up = cam.pan(0.0, 0.1)
    assert up.target[1] < cam.target[1]
    with pytest.raises(ValueError):
        cam.zoom(0)
    with pytest.raises(ValueError):
        OrbitCamera(distance=-1)
    with pytest.raises(ValueError):
        OrbitCamera(near=2, far=1)


@pytest.mark.parametrize("fov", [30.0, 0.0])
def test_fit_frames_the_box(fov):
    bounds = np.array([[-0.3, 1.2, -0.2], [0.25, 1.9, 0.15]])
    cam = OrbitCamera(fov=fov).orbit(35, 20).fit(bounds)
    corners = np.array([[x, y, z] for x in bounds[:, 0] for y in bounds[:, 1] for z in bounds[:, 2]])
    px = cam.project(corners, (300, 300))
    assert np.all((px[:, :2] > 0) & (px[:, :2] < 300))
    assert np.all(np.abs(px[:, 2]) < 1)
    assert np.allclose(cam.target, bounds.mean(axis=0))
    assert cam.yaw == 35 and cam.pitch == 20
    with pytest.raises(ValueError):
        cam.fit([[0, 0, 0], [-1, 1, 1]])


def test_projection_conventions():
    cam = OrbitCamera()
    m = cam.projection_matrix(2.0)
    assert m.shape == (4, 4) and m.dtype == np.float32
    assert np.array_equal(np.frombuffer(gl_bytes(m), np.float32).reshape(4, 4), m.T)
    ortho = OrbitCamera(fov=0, ortho_height=0.5)
    px = ortho.project([np.add(ortho.target, (0, 0.25, 0))], (100, 100))
    assert px[0, 1] == pytest.approx(0.0, abs=1e-4)  # half the ortho height reaches the top edge
    with pytest.raises(ValueError):
        cam.projection_matrix(0)


def test_orbit_control_events():
    cam = OrbitCamera()
    c = OrbitControl(cam, cam, bounds=np.array([[-0.1, 1.5, -0.1], [0.1, 1.7, 0.1]]))
    assert c.drag(50, 0, 100) == cam  # no button held
    c.press(0, 0, 0)
    assert c.dragging
    assert c.drag(10, 0, 100).yaw == pytest.approx(-4.0)
    c.release()
    c.press(1, 0, 0)
    assert c.drag(0, -10, 100).target[1] < cam.target[1] - 1e-3
    c.release()
    assert c.scroll(1).distance < cam.distance
    assert np.allclose(c.key("f").target, [0, 1.6, 0])
    assert c.key("r") == cam


def test_load_for_view_errors(tmp_path):
    with pytest.raises(ValueError, match="nope.obj"):
        load_for_view(tmp_path / "nope.obj")
    bad = tmp_path / "x.hairsession"
    bad.write_bytes(b"junk")
    with pytest.raises(ValueError, match="x.hairsession"):
        load_for_view(bad)


def test_load_for_view_reads_a_session(tmp_path):
    from hairsketch.session.operations import make_op, strands_outputs
    from hairsketch.session.session import Session

    empty = Session()
    empty.save(tmp_path / "empty.hairsession")
    with pytest.raises(ValueError, match="no strands"):
        load_for_view(tmp_path / "empty.hairsession")
    strands = vertical_strands(3)
    s = Session()
    outputs = {
        "orientation": np.zeros((2, 8, 8), np.float32),
        "field": np.zeros((3, 4, 4, 4), np.float32),
        "field_view": {"yaw": 0, "pitch": 0, "roll": 0},
        **strands_outputs(strands),
    }
    s.record(make_op("build", {"roots": 3}, outputs))
    s.save(tmp_path / "built.hairsession")
    assert load_for_view(tmp_path / "built.hairsession").equals(strands)


def test_cli_view_bad_file_is_one_line(tmp_path, capsys):
    from hairsketch.cli import main

    assert main(["view", str(tmp_path / "missing.hair")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("hairsketch view: error:") and "\n" not in err


# -- GL -----------------------------------------------------------------------------------

RED = (0.8, 0.02, 0.02)
SIZE = (160, 120)


@pytest.fixture(scope="module")
def gl():
    pytest.importorskip("moderngl", reason="moderngl not installed: pip install moderngl")
    from hairsketch.app import strand_gl

    try:
        ctx = strand_gl.create_context()
    except RuntimeError as e:
        pytest.skip(f"no EGL: {e}")
    yield strand_gl, ctx
    ctx.release()


def vertical_strands(n=8, width=None) -> Strands:
    """n vertical strands in front of the face, roots at the top, spread over x in [-0.15, 0.15]."""
    t = np.linspace(0, 1, 12)[:, None]
    lines = [
        np.hstack([np.full_like(t, x), 1.75 - 0.3 * t, np.full_like(t, 0.2)])
        for x in np.linspace(-0.15, 0.15, n)
    ]
    return Strands.from_list(lines, colors=RED, widths=width)


def is_red(img):
    return (img[..., 0].astype(int) - img[..., 1] > 40) & (img[..., 0] > 60)


def render(gl, strands=None, bust=False, camera=OrbitCamera(), size=SIZE, occlusion=None, **style):
    strand_gl, ctx = gl
    r = strand_gl.StrandRenderer(ctx, size, samples=4, style=strand_gl.StrandStyle(**style))
    if bust:
        from hairsketch.core.bust import Bust

        b = Bust.default()
        r.set_bust(b.vertices, b.faces)
    r.set_strands(strands, occlusion)
    r.render(camera)
    img = r.read()
    r.release()
    return img


def test_create_context_failure_names_the_packages(monkeypatch):
    moderngl = pytest.importorskip("moderngl", reason="moderngl not installed: pip install moderngl")
    from hairsketch.app import strand_gl

    def fail(**kwargs):
        raise Exception("no display")

    monkeypatch.setattr(moderngl, "create_standalone_context", fail)
    with pytest.raises(RuntimeError, match="libegl1 libgl1-mesa-dri"):
        strand_gl.create_context()


def test_strip_indices(gl):
    strand_gl, _ = gl
    idx = strand_gl.strip_indices(np.array([0, 3, 4, 6]))
    assert idx.tolist() == [0, 0, 1, 2, 3, 4, 5, 5, 8, 8, 9, 10, 11, 11]
    assert strand_gl.strip_indices(np.array([0, 1])).size == 0


def test_strands_appear_exactly_where_they_project(gl):
    strands = vertical_strands()
    img = render(gl, strands)
    assert img.shape == (*SIZE[::-1], 3) and img.dtype == np.uint8
    red = is_red(img)
    px = OrbitCamera().project(strands.points, SIZE)
    near = np.zeros_like(red)
    for i in range(len(strands)):
        p = px[strands.offsets[i] : strands.offsets[i + 1]]
        x = int(np.floor(p[0, 0]))
        rows = np.arange(int(np.ceil(p[:, 1].min())) + 1, int(np.floor(p[:, 1].max())) - 1)
        near[rows.min() - 2 : rows.max() + 3, x - 2 : x + 3] = True
        # every row along the strand is covered, within a pixel of the projected line
        assert red[rows][:, x - 1 : x + 2].any(axis=1).all(), f"strand {i} has gaps"
    assert red.sum() >= 8 * 40
    assert not (red & ~near).any(), "hair pixels where no strand projects"


def test_thin_strands_stay_visible_and_wide_ones_are_wide(gl):
    thin = is_red(render(gl, vertical_strands(1, width=1e-6)))
    assert thin.sum() >= 30  # about one pixel by the strand's ~45 px length
    wide_w = 0.03
    wide = is_red(render(gl, vertical_strands(1, width=wide_w), taper=0.0))
    cam = OrbitCamera()
    expected_px = wide_w / cam.visible_height() * SIZE[1] * cam.distance / (cam.distance - 0.2)
    row = wide[int(SIZE[1] * 0.4)]
    assert abs(row.sum() - expected_px) <= 1.5


def test_root_darker_than_tip_and_strands_vary(gl):
    strands = vertical_strands(6, width=0.02)
    img = render(gl, strands, taper=0.0, specular=(0.0, 1.0, 0.0, 1.0)).astype(float)
    px = OrbitCamera().project(strands.points, SIZE)
    means = []
    for i in range(len(strands)):
        p = px[strands.offsets[i] : strands.offsets[i + 1]]
        x = int(p[0, 0])
        root = img[int(p[0, 1]) + 2, x, 0]
        tip = img[int(p[-1, 1]) - 3, x, 0]
        assert root < tip - 10
        means.append(img[int(p[:, 1].mean()), x, 0])
    assert np.ptp(means) > 2  # per-strand jitter
    flat = render(gl, strands, taper=0.0, specular=(0.0, 1.0, 0.0, 1.0), jitter=0.0).astype(float)
    flat_means = [
        flat[
            int(px[strands.offsets[i] : strands.offsets[i + 1], 1].mean()), int(px[strands.offsets[i], 0]), 0
        ]
        for i in range(len(strands))
    ]
    assert np.ptp(flat_means) < np.ptp(means)


def test_occlusion_darkens_hair_near_the_bust(gl):
    from hairsketch.core.bust import Bust

    strand_gl, ctx = gl
    strands = vertical_strands(6, width=0.01)
    far = strand_gl.bust_occlusion(strands.points, Bust.default())
    assert far.shape == (strands.n_points,) and far.dtype == np.float32 and far.min() == 1.0  # z = 0.2: clear
    near = strand_gl.bust_occlusion(strands.points - np.float32([0, 0, 0.2]), Bust.default())
    assert near.min() < 0.5 and near.max() <= 1.0
    lit = render(gl, strands).astype(float)
    dark = render(gl, strands, occlusion=np.full(strands.n_points, 0.3)).astype(float)
    mask = is_red(lit.astype(np.uint8))
    assert dark[mask, 0].mean() < lit[mask, 0].mean() - 20
    r = strand_gl.StrandRenderer(ctx, SIZE)
    with pytest.raises(ValueError, match="occlusion"):
        r.set_strands(strands, np.ones(3))
    r.release()


def test_bust_is_drawn_and_background_is_dark_grey(gl):
    img = render(gl, None, bust=True)
    bg = np.round(np.array(gl[0].StrandStyle().background) * 255)
    assert np.abs(img[2, 2].astype(int) - bg).max() <= 1
    face = OrbitCamera().project([[0.0, 1.65, 0.12]], SIZE)[0]
    assert np.abs(img[int(face[1]), int(face[0])].astype(int) - bg).max() > 20
    covered = (np.abs(img.astype(int) - bg).max(axis=2) > 8).mean()
    assert 0.15 < covered < 0.8


def test_hair_in_front_of_bust_and_orbit_changes_image(gl):
    strands = vertical_strands()
    front = render(gl, strands, bust=True)
    assert is_red(front).sum() >= 8 * 40  # not hidden by the bust (strands at z = 0.2, face at <= 0.14)
    back = render(gl, strands, bust=True, camera=OrbitCamera(yaw=180))
    assert is_red(back).sum() < is_red(front).sum() / 4  # behind the head now
    turned = render(gl, strands, bust=True, camera=OrbitCamera(yaw=40))
    assert np.abs(turned.astype(int) - front).mean() > 3


def test_resize_and_rerender(gl):
    strand_gl, ctx = gl
    r = strand_gl.StrandRenderer(ctx, SIZE)
    r.set_strands(vertical_strands())
    r.render(OrbitCamera())
    r.resize((100, 60))
    r.render(OrbitCamera())
    img = r.read()
    assert img.shape == (60, 100, 3) and is_red(img).sum() > 20
    r.render(OrbitCamera(), antialias=False)
    fast = r.read()
    assert abs(int(is_red(fast).sum()) - int(is_red(img).sum())) < 0.5 * is_red(img).sum()
    assert not np.array_equal(fast, img)  # no MSAA: hard edges
    r.set_strands(None)
    r.render(OrbitCamera())
    assert not is_red(r.read()).any()
    with pytest.raises(ValueError):
        r.resize((0, 10))
    with pytest.raises(ValueError):
        r.set_bust(np.zeros((3, 3)), np.array([[0, 1, 5]]))
    r.release()


def test_viewer_opens_a_window_under_xvfb(tmp_path):
    pytest.importorskip("glfw", reason="glfw not installed: pip install glfw")
    if shutil.which("xvfb-run") is None:
        pytest.skip("no xvfb-run: apt-get install xvfb xauth")
    from hairsketch.strands.io import save_strands

    path = tmp_path / "few.obj"
    save_strands(path, vertical_strands(5))
    code = (
        "from hairsketch.app.viewer import run_viewer;"
        f"print('frames', run_viewer({str(path)!r}, size=(160, 100), max_frames=3))"
    )
    r = subprocess.run(
        ["xvfb-run", "-a", sys.executable, "-c", code], capture_output=True, text=True, timeout=60
    )
    if "cannot open" in r.stderr and r.returncode != 0:
        pytest.skip(f"no window under Xvfb: {r.stderr.strip().splitlines()[-1]}")
    assert r.returncode == 0, r.stderr
    assert "frames 3" in r.stdout


def test_level_of_detail_draws_every_kth_strand(gl, monkeypatch):
    strand_gl, ctx = gl
    offsets = np.array([0, 3, 4, 6, 9])
    every2 = strand_gl.strip_indices(offsets, 2)  # strands 0 and 2 (strand 1 is too short anyway)
    assert every2.tolist() == [0, 0, 1, 2, 3, 4, 5, 5, 8, 8, 9, 10, 11, 11]
    monkeypatch.setattr(strand_gl, "LOD_STRANDS", 4)
    strands = vertical_strands(16)
    r = strand_gl.StrandRenderer(ctx, SIZE, samples=0, style=strand_gl.StrandStyle(min_px_width=1.0))
    r.set_strands(strands)
    assert r.lod_step == 4
    r.render(OrbitCamera())
    full = is_red(r.read())
    r.render(OrbitCamera(), antialias=False, lod=True)
    lod = is_red(r.read())
    r.release()
    cols = lambda m: np.flatnonzero(m.any(axis=0))  # noqa: E731
    runs = lambda c: 1 + int((np.diff(c) > 1).sum())  # noqa: E731
    assert runs(cols(full)) == 16 and runs(cols(lod)) == 4  # four strands drawn, not sixteen
    assert 0 < lod.sum() < full.sum()


def test_sketch_backdrop_matches_the_cpu_render_of_the_view(gl):
    """The GL backdrop of a sketch view puts the bust where the sketch's own pixels do."""
    from hairsketch.app.backdrop import GLBackdrop
    from hairsketch.core.bust import Bust
    from hairsketch.core.frame import View

    _, ctx = gl
    bust = Bust.default()
    g = GLBackdrop(ctx, bust, 128)
    for view in (View(), View(60.0, 20.0, 15.0)):
        img = g.picture(view).astype(int)
        drawn = np.abs(img - img[0, 0]).max(axis=2) > 12
        ref = bust.raster(view, 128).face_id >= 0  # the bust z-buffered in the sketch view's pixels
        iou = (drawn & ref).sum() / (drawn | ref).sum()
        assert iou > 0.95, (view, iou)
    g.release()


def test_viewer_frames_the_hair_with_f():
    from hairsketch.app.viewer import viewer_control

    strands = vertical_strands(5)
    c = viewer_control(strands)
    cam = c.key("f")  # was: float() argument must be ... 'method'
    assert np.allclose(cam.target, strands.bounds().mean(0), atol=1e-6) and cam.distance < 1.0


def test_strip_indices_every_kth_vertex_keeps_each_strands_last(gl):
    strand_gl, _ = gl
    idx = strand_gl.strip_indices(np.array([0, 5, 7]), vstep=2)  # strand 0: vertices 0 2 4; strand 1: 5 6
    assert idx.tolist() == [0, 0, 1, 4, 5, 8, 9, 9, 10, 10, 11, 12, 13, 13]
    assert strand_gl.strip_indices(np.array([0, 5]), vstep=3).tolist() == [0, 0, 1, 6, 7, 8, 9, 9]
    rng = np.random.default_rng(0)
    offsets = np.concatenate([[0], np.cumsum(rng.integers(0, 30, 200))])
    for step, vstep in ((1, 1), (3, 1), (2, 4), (7, 5)):
        want = []
        for a, b in zip(offsets[:-1][::step], offsets[1:][::step], strict=True):
            if b - a < 2:
                continue
            picks = list(range(a, b - 1, vstep)) + [b - 1]
            gl_ids = [2 * p + side for p in picks for side in (0, 1)]
            want += [gl_ids[0]] + gl_ids + [gl_ids[-1]]
        assert strand_gl.strip_indices(offsets, step, vstep).tolist() == want, (step, vstep)
        assert strand_gl.strip_length(offsets, step, vstep) == len(want)  # without building them


def test_coarse_bust_keeps_its_silhouette_with_far_fewer_triangles(gl):
    from hairsketch.core.bust import Bust

    strand_gl, ctx = gl
    bust = Bust.default()
    v, f = strand_gl.cluster_mesh(bust.vertices, bust.faces, strand_gl.LOD_BUST_CELL)
    assert len(f) < 0.5 * len(bust.faces) and f.min() >= 0 and f.max() < len(v)
    assert np.all((f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2]))
    assert len(np.unique(np.sort(f, axis=1), axis=0)) == len(f)
    assert np.all(v >= bust.vertices.min(0) - 1e-6) and np.all(v <= bust.vertices.max(0) + 1e-6)
    r = strand_gl.StrandRenderer(ctx, (320, 240), samples=0)
    r.set_bust(bust.vertices, bust.faces, bust.vertex_normals)
    bg = np.array(strand_gl.StrandStyle().background) * 255
    masks = []
    for yaw in (0.0, 90.0, 180.0):
        cam = OrbitCamera(yaw=yaw)
        r.render(cam, antialias=False, lod=False, scale=2)  # the whole bust, at half size
        full = np.abs(r.read().astype(float) - bg).max(axis=2) > 8
        r.render(cam, antialias=False, lod=True, scale=2)  # its coarse copy
        coarse = np.abs(r.read().astype(float) - bg).max(axis=2) > 8
        masks.append((full, coarse))
    r.release()
    for full, coarse in masks:
        assert full.shape == (120, 160) and full.sum() > 2000
        assert (full & coarse).sum() / (full | coarse).sum() > 0.97


def test_a_frame_drawn_at_a_scale_reads_back_at_its_own_size(gl):
    strand_gl, ctx = gl
    r = strand_gl.StrandRenderer(ctx, (161, 121), samples=0, style=strand_gl.StrandStyle(min_px_width=1.0))
    r.set_strands(vertical_strands(8))
    r.render(OrbitCamera(), antialias=False, lod=True, scale=2)
    small = r.read()
    r.render(OrbitCamera())
    full = r.read()
    r.release()
    assert small.shape == (61, 81, 3) and full.shape == (121, 161, 3)
    cols = lambda m: np.flatnonzero(m.any(axis=0))  # noqa: E731
    runs = lambda c: 1 + int((np.diff(c) > 1).sum())  # noqa: E731
    assert runs(cols(is_red(small))) == 8 == runs(cols(is_red(full)))  # the same strands, half the size
    # the strands sit where the full frame has them (to a pixel of the half-size grid)
    assert abs(cols(is_red(small)).mean() * 2 - cols(is_red(full)).mean()) < 2.5


def test_vertex_rows_match_the_strands_tangents_and_arclength(gl):
    """The upload's one-pass rows equal ``Strands.tangents`` and arclength / length, short strands too."""
    strand_gl, _ = gl
    rng = np.random.default_rng(3)
    lines = [np.cumsum(rng.normal(size=(n, 3)), axis=0) for n in (1, 5, 2, 1, 9, 3)]
    s = Strands.from_list(lines)
    points, tangents = strand_gl._vertex_rows(s)
    lengths = np.repeat(s.lengths, s.counts)
    u = np.where(lengths > 0, s.arclength / np.where(lengths > 0, lengths, 1.0), 0.0)
    assert np.allclose(tangents[:, :3], s.tangents, atol=1e-6)
    assert np.array_equal(tangents[:, 3], s.strand_index)
    assert np.allclose(points[:, 3], u, atol=1e-6) and np.array_equal(points[:, :3], s.points)
    assert not tangents[s.offsets[0], :3].any()  # a single vertex has no direction
    padded, _ = strand_gl._vertex_rows(s, padded=True)
    assert padded.shape == (1, strand_gl.TEX_WIDTH, 4) and np.array_equal(padded[0, : s.n_points], points)


def test_two_renderers_share_one_hairs_arrays_and_a_preview_keeps_them(gl, monkeypatch):
    """The strand view and the backdrop upload one hair from arrays computed once; a deform preview
    writes into a copy of its own, so the other renderer (and a later upload) keeps the hair."""
    strand_gl, ctx = gl
    monkeypatch.setattr(strand_gl, "LOD_STRANDS", 2)  # a level of detail: every 3rd strand
    hair = vertical_strands(6)
    a = strand_gl.StrandRenderer(ctx, SIZE, samples=0)
    b = strand_gl.StrandRenderer(ctx, SIZE, samples=0)
    a.set_strands(hair)
    b.set_strands(hair)
    assert np.shares_memory(a._rows[0], b._rows[0])  # computed once
    shared = a._rows[0].copy()
    a.update_points(hair.with_points(hair.points + np.float32(0.05)))
    assert np.array_equal(b._rows[0], shared) and not np.array_equal(a._rows[0], shared)
    assert np.array_equal(strand_gl.strand_textures(hair)[0].reshape(-1, 4), shared)
    b.render(OrbitCamera(), antialias=False, lod=True)  # a level of detail only: no full index yet
    assert b._strand_vao is None
    b.render(OrbitCamera())
    assert b._strand_vao is not None and is_red(b.read()).any()
    a.release()
    b.release()
