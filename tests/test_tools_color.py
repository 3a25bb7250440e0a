"""Colour, gradient and texture (hairsketch/tools/color.py) and per-vertex colours through every format."""

import numpy as np
import pytest

from hairsketch.core.frame import View
from hairsketch.core.render import RenderConfig, render
from hairsketch.core.strands import DEFAULT_COLOR, Strands
from hairsketch.session.operations import strands_from, strands_outputs
from hairsketch.strands.formats import alembic
from hairsketch.strands.formats.common import StrandFileError
from hairsketch.strands.io import load_strands, save_strands
from hairsketch.tools import color as color_mod
from hairsketch.tools.color import color_strands, srgb_decode, srgb_encode, texture_strands
from hairsketch.tools.errors import ToolError

RED, BLUE = [0.8, 0.05, 0.02], [0.02, 0.1, 0.9]


@pytest.fixture(scope="module")
def hair():
    s = load_strands("samples/hair/wavy.data")
    return s.subset(np.arange(0, len(s), 20))  # 200 strands


def test_gradient_runs_root_to_tip_in_arclength(hair):
    sel = np.zeros(len(hair), bool)
    sel[::2] = True
    out = color_strands(hair, RED, BLUE, sel)
    assert out.per_vertex_colors and out.colors.shape == (hair.n_points, 3)
    np.testing.assert_array_equal(out.points, hair.points)
    vc = out.vertex_colors
    roots, tips = hair.offsets[:-1], hair.offsets[1:] - 1
    np.testing.assert_allclose(vc[roots[sel]], np.broadcast_to(RED, (sel.sum(), 3)), atol=1e-6)
    np.testing.assert_allclose(vc[tips[sel]], np.broadcast_to(BLUE, (sel.sum(), 3)), atol=1e-6)
    f = hair.arclength / hair.lengths[hair.strand_index]
    rows = sel[hair.strand_index]
    enc = srgb_encode(RED) * (1 - f[rows, None]) + srgb_encode(BLUE) * f[rows, None]  # mixed as seen
    np.testing.assert_allclose(vc[rows], srgb_decode(enc), atol=1e-6)
    grey = np.linspace(0, 1, 11)
    np.testing.assert_allclose(srgb_decode(srgb_encode(grey)), grey, atol=1e-12)
    # the others keep their colour, now repeated along them
    np.testing.assert_array_equal(vc[~rows], np.repeat(hair.colors[~sel], hair.counts[~sel], axis=0))
    np.testing.assert_array_equal(out.strand_colors[~sel], hair.colors[~sel])


def test_plain_colour_stays_per_strand_and_paints_over_a_gradient(hair):
    out = color_strands(hair, RED)
    assert not out.per_vertex_colors
    np.testing.assert_allclose(out.colors, np.broadcast_to(RED, out.colors.shape), atol=1e-7)
    grad = color_strands(hair, RED, BLUE)
    sel = np.zeros(len(hair), bool)
    sel[:5] = True
    over = color_strands(grad, [0.5, 0.5, 0.5], selection=sel)
    assert over.per_vertex_colors
    rows = sel[hair.strand_index]
    np.testing.assert_allclose(over.colors[rows], 0.5, atol=1e-7)
    np.testing.assert_array_equal(over.colors[~rows], grad.colors[~rows])


def test_texture_uses_the_alembic_groom_root_uv(hair):
    assert color_mod.groom_root_uv is alembic.groom_root_uv  # one shared function
    # left half red, right half blue: u grows toward +x (the bust's left)
    img = np.zeros((16, 16, 3))
    img[:, :8] = RED
    img[:, 8:] = BLUE
    out = texture_strands(hair, img)
    uv = alembic.groom_root_uv(hair.roots)
    left, right = uv[:, 0] < 0.45, uv[:, 0] > 0.55
    assert left.any() and right.any()
    np.testing.assert_allclose(out.colors[left], np.broadcast_to(RED, (left.sum(), 3)), atol=1e-6)
    np.testing.assert_allclose(out.colors[right], np.broadcast_to(BLUE, (right.sum(), 3)), atol=1e-6)
    assert np.all(hair.roots[right, 0] > hair.roots[left, 0].max() - 0.02)
    # rows: v runs down the image's rows (toward +z, the face)
    ramp = np.repeat(np.linspace(0, 1, 32)[:, None, None], 32, axis=1).repeat(3, axis=2)
    shade = texture_strands(hair, ramp).colors[:, 0]
    np.testing.assert_allclose(shade, np.clip(uv[:, 1] * 32 - 0.5, 0, 31) / 31, atol=1e-5)
    # uint8 images are taken as 0..255, a selection limits it
    sel = np.zeros(len(hair), bool)
    sel[3] = True
    one = texture_strands(hair, np.full((4, 4, 3), 255, np.uint8), sel)
    np.testing.assert_allclose(one.colors[3], 1.0)
    np.testing.assert_array_equal(one.colors[~sel], hair.colors[~sel])


FORMATS = [".obj", ".abc", ".usda", ".usdc", ".usd", ".hair"]


@pytest.mark.parametrize("ext", FORMATS)
def test_colour_round_trips_through_every_export(hair, tmp_path, ext):
    grad = color_strands(hair, RED, BLUE)
    sel = np.zeros(len(hair), bool)
    sel[::3] = True
    for strands in (
        grad,
        color_strands(hair, BLUE, selection=sel),
        texture_strands(hair, np.random.default_rng(0).random((8, 8, 3))),
    ):
        path = tmp_path / f"hair{ext}"
        save_strands(path, strands)
        back = load_strands(path)
        assert back.per_vertex_colors == strands.per_vertex_colors
        if ext == ".obj":  # OBJ stores sRGB-encoded colours (Blender reads them so): within 1e-6
            np.testing.assert_allclose(back.colors, strands.colors, rtol=0, atol=1e-6)
        else:
            np.testing.assert_array_equal(back.colors, strands.colors)  # bit for bit
        np.testing.assert_array_equal(back.points, strands.points)


def test_data_format_has_no_colours_and_the_session_keeps_them(hair, tmp_path):
    grad = color_strands(hair, RED, BLUE)
    save_strands(tmp_path / "h.data", grad)
    back = load_strands(tmp_path / "h.data")
    np.testing.assert_allclose(back.colors, np.broadcast_to(DEFAULT_COLOR, back.colors.shape), atol=1e-7)
    assert strands_from(strands_outputs(grad)).equals(grad)


def test_obj_writes_one_colour_per_vertex_line(tmp_path):
    s = color_strands(
        Strands.from_list([[[0, 1.9, 0.3], [0, 1.8, 0.3], [0, 1.7, 0.3]]]), [1, 0, 0], [0, 0, 1]
    )
    save_strands(tmp_path / "g.obj", s)
    v = [ln.split()[4:] for ln in (tmp_path / "g.obj").read_text().splitlines() if ln.startswith("v ")]
    # the gradient's middle, mixed in sRGB, and OBJ stores sRGB-encoded colours: 0.5 in the file
    np.testing.assert_allclose(np.array(v, float), [[1, 0, 0], [0.5, 0, 0.5], [0, 0, 1]], atol=1e-6)
    bad = Strands(s.points, s.offsets, np.array([[0, 0, 0], [np.nan, 0, 0], [0, 0, 0]], np.float32))
    with pytest.raises(StrandFileError, match="strand 0 vertex 1 has a non-finite color"):
        save_strands(tmp_path / "bad.obj", bad)


def test_render_shows_the_gradient():
    lines = [
        np.stack([np.full(40, x), np.linspace(1.95, 1.35, 40), np.full(40, 0.26)], 1) for x in (-0.05, 0.05)
    ]
    s = color_strands(Strands.from_list(lines), [1.0, 0.0, 0.0], [0.0, 0.0, 1.0])
    img = render(s, None, View(), RenderConfig(size=128, supersample=1, shadow=0.0)).astype(float)
    hair_px = img.sum(2) > img[0, 0].sum() + 30
    rows = np.flatnonzero(hair_px.any(1))
    top, bottom = img[rows[:5]][hair_px[rows[:5]]], img[rows[-5:]][hair_px[rows[-5:]]]
    assert top[:, 0].mean() > 2 * top[:, 2].mean()  # red at the roots
    assert bottom[:, 2].mean() > 2 * bottom[:, 0].mean()  # blue at the tips
    plain = render(color_strands(Strands.from_list(lines), [1.0, 0.0, 0.0]), None, View(),
                   RenderConfig(size=128, supersample=1, shadow=0.0)).astype(float)  # fmt: skip
    assert plain[rows[-5:]][hair_px[rows[-5:]]][:, 0].mean() > 2 * bottom[:, 0].mean()


@pytest.mark.parametrize(
    "args, words",
    [
        (([1.2, 0, 0],), "out of range"),
        (([-0.1, 0, 0],), "out of range"),
        (([0.5, 0.5],), "three numbers"),
        (([0.5, 0.5, np.nan],), "out of range"),
        (([0.5, 0.5, 0.5], [2, 0, 0]), "tip colour .* out of range"),
        (("red",), "three numbers"),
    ],
)
def test_bad_colours_are_tool_errors(hair, args, words):
    with pytest.raises(ToolError, match=words):
        color_strands(hair, *args)


def test_bad_texture_selection_and_no_hair(hair):
    for img, words in ((np.zeros((4, 4)), "shape"), (np.full((2, 2, 3), 1.5), "out of range"),
                       (np.zeros((0, 4, 3)), "shape")):  # fmt: skip
        with pytest.raises(ToolError, match=words):
            texture_strands(hair, img)
    with pytest.raises(ToolError, match="selection is empty"):
        color_strands(hair, RED, selection=np.zeros(len(hair), bool))
    with pytest.raises(ToolError, match="no hair yet"):
        color_strands(Strands.empty(), RED)
    with pytest.raises(ToolError, match="no hair yet"):
        texture_strands(None, np.zeros((2, 2, 3)))


def test_strands_carry_per_vertex_colours_through_their_operations():
    a = Strands.from_list([[[0, 0, 0], [1, 0, 0], [2, 0, 0]], [[0, 1, 0], [0, 2, 0]]])
    c = np.arange(15, dtype=np.float32).reshape(5, 3) / 15
    s = a.with_colors(c)
    assert s.per_vertex_colors and not a.per_vertex_colors
    np.testing.assert_array_equal(s.vertex_colors, c)
    np.testing.assert_allclose(s.strand_colors, [c[:3].mean(0), c[3:].mean(0)], atol=1e-7)
    np.testing.assert_array_equal(a.vertex_colors, np.repeat(a.colors, a.counts, axis=0))
    np.testing.assert_array_equal(s.subset([1]).colors, c[3:])
    np.testing.assert_array_equal(s.truncated([2, 2]).colors, c[[0, 1, 3, 4]])
    r = s.resampled(5)  # colours interpolated like the points
    np.testing.assert_allclose(r.colors[:5], np.linspace(c[0], c[2], 5), atol=1e-6)
    both = Strands.concatenate([a, s])  # mixed: per vertex for all
    assert both.per_vertex_colors
    np.testing.assert_array_equal(both.colors, np.concatenate([a.vertex_colors, c]))
    assert s.with_points(s.points + 1).per_vertex_colors
    single = Strands.from_list([[[0, 0, 0]], [[1, 1, 1]]], colors=np.eye(3)[:2])  # N == S: per strand
    assert not single.per_vertex_colors
    with pytest.raises(ValueError, match="colors must have shape"):
        Strands(a.points, a.offsets, np.zeros((4, 3)))
