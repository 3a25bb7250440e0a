"""tools/project.py: the sketch.json pixel frame of a view, consistent with the rasterizers."""

import numpy as np
import pytest

from hairsketch.core.bust import Bust
from hairsketch.core.frame import FULL, View
from hairsketch.core.raster import hair_maps
from hairsketch.core.strands import Strands
from hairsketch.tools.errors import ToolError
from hairsketch.tools.project import pixel_scale, project_points, unproject

VIEWS = [View(), View(90), View(-35, 20, 5), View(180)]


@pytest.mark.parametrize("view", VIEWS)
@pytest.mark.parametrize("size", [(128, 128), (512, 512), (300, 200)])
def test_round_trip(view, size):
    rng = np.random.default_rng(0)
    p = FULL.lo + rng.random((50, 3)) * (FULL.hi - FULL.lo)
    xy, depth = project_points(p, view, size)
    assert xy.shape == (50, 2) and depth.shape == (50,)
    np.testing.assert_allclose(unproject(xy, depth, view, size), p, atol=1e-12)


@pytest.mark.parametrize("view", VIEWS)
def test_square_image_is_the_box_pixel_frame(view):
    rng = np.random.default_rng(1)
    p = FULL.lo + rng.random((20, 3)) * (FULL.hi - FULL.lo)
    xy, depth = project_points(p, view, (128, 128))
    q = view.apply(p)
    np.testing.assert_allclose(xy, FULL.world_to_pixel(q, 128), atol=1e-12)
    np.testing.assert_allclose(depth, q[:, 2])


def test_rectangular_image_scales_each_axis():
    p = np.array([[0.01, 1.5, 0.05]])
    a, _ = project_points(p, View(), (512, 512))
    b, _ = project_points(p, View(), (256, 1024))
    np.testing.assert_allclose(b, a * [0.5, 2.0], atol=1e-12)
    np.testing.assert_allclose(pixel_scale((512, 512)), FULL.cell * 128 / 512)


@pytest.mark.parametrize("view", [View(), View(60, 10)])
def test_agrees_with_the_hair_maps_pixel(view):
    """A short strand projected here lies in the pixels hair_maps draws it in, nearer is larger."""
    rng = np.random.default_rng(2)
    for _ in range(10):
        c = FULL.center + (rng.random(3) - 0.5) * 0.2
        pts = np.stack([c, c + [0.0, -0.012, 0.0]])  # about 3 pixels long at 128
        world = view.unapply(pts)
        xy, depth = project_points(world, view, (128, 128))
        maps = hair_maps(Strands.from_list([world]).rotated(view), 128)
        cols, rows = np.floor(xy).astype(int).T
        assert maps.mask[rows, cols].all()
        np.testing.assert_allclose(maps.depth[rows[0], cols[0]], FULL.normalize_depth(depth.max()), atol=1e-5)


def test_bust_zbuffer_unprojects_onto_the_bust():
    """Each bust z-buffer pixel centre, unprojected at its z, lies on the bust surface."""
    bust = Bust.default()
    view = View(30, -10)
    z = bust.front_z(view, 128)
    r, c = np.nonzero(np.isfinite(z))
    xy = np.stack([c + 0.5, r + 0.5], axis=1)
    world = unproject(xy, z[r, c], view, (128, 128))
    assert len(world) > 1000
    assert np.quantile(np.abs(bust.sdf(world)), 0.95) < 0.3 * FULL.cell


def test_bad_image_size():
    with pytest.raises(ToolError, match="image_size"):
        project_points(np.zeros((1, 3)), View(), (0, 10))
