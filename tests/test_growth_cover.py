"""Growth covers the scalp under the hair (issue 18): roots under an empty layer still grow."""

from __future__ import annotations

import numpy as np
import pytest

from hairsketch.core.frame import HALF
from hairsketch.core.raster import voxelize
from hairsketch.core.strands import Strands
from hairsketch.strands.growth import GrowthConfig, GrowthError, grow_strands, scalp_start
from hairsketch.strands.growth_volume import _padded_distance, scalp_fill


@pytest.fixture(scope="module")
def lifted(bust):
    """A falling style 4.5 cells over the scalp whose field is empty below 3 cells (out of the
    roots' lift of 2 cells), and empty on the left (x < 0): a bald side. Its field."""
    roots, normals = bust.scalp_roots(800, seed=5)
    s = np.linspace(0.0, 0.25, 60)[None, :, None]
    off = 4.5 * HALF.cell  # the hair lies 4.5 cells over the scalp
    lift = np.minimum(s, off)
    pts = roots[:, None] + normals[:, None] * lift + np.array([0.0, -1.0, 0.0]) * np.maximum(s - off, 0.0)
    pts = bust.project_out(pts.reshape(-1, 3).astype(np.float64), off).reshape(pts.shape)
    field = voxelize(Strands.from_array(pts[roots[:, 0] > 0.0]), HALF)
    field[:, _padded_distance(bust, HALF)[2:-2, 2:-2, 2:-2] < 3.0 * HALF.cell] = 0.0
    return field


def _grown_roots(field, bust, config):
    """The scalp roots (R, 3) that grew a first-pass strand."""
    s = grow_strands(field, bust, config)
    roots, _ = scalp_start(bust, config)
    if len(s) == 0:
        return roots, np.zeros(len(roots), bool)
    d = np.linalg.norm(roots[:, None] - s.roots[None].astype(np.float64), axis=2).min(axis=1)
    return roots, d < 1e-6


def test_roots_under_an_empty_scalp_layer_grow_and_a_bald_side_stays_bald(bust, lifted):
    cfg = GrowthConfig(n_roots=400, seed=1, second_pass=None)
    roots, without = _grown_roots(
        lifted, bust, GrowthConfig(n_roots=400, seed=1, second_pass=None, scalp_reach=None)
    )
    _, with_fill = _grown_roots(lifted, bust, cfg)
    haired = roots[:, 0] > 0.02  # under the hair, away from the parting
    bald = roots[:, 0] < -6 * HALF.cell  # farther than the reach from any hair
    assert haired.sum() > 100 and bald.sum() > 40
    assert without[haired].mean() < 0.2  # the lift (2 cells) does not reach the hair
    assert with_fill[haired].mean() > 0.75
    assert not with_fill[bald].any()


def test_filled_cells_lie_on_the_scalp_and_never_point_into_it(bust, lifted):
    roots, _ = scalp_start(bust, GrowthConfig(n_roots=400, seed=1))
    out = scalp_fill(lifted, bust, roots, reach=3.0, layer=2.0)
    before = np.einsum("cdhw,cdhw->dhw", lifted, lifted) >= 0.5
    after = np.einsum("cdhw,cdhw->dhw", out, out) >= 0.5
    new = after & ~before
    assert new.sum() > 50 and (after | ~before).all()  # filled, nothing lost
    np.testing.assert_array_equal(out[:, before], lifted[:, before])
    centres = HALF.cell_centers()[new]
    assert bust.sdf(centres).max() < 3.0 * HALF.cell  # under the hair
    n = bust.sdf_gradient(centres)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    v = out[:, new].T
    np.testing.assert_allclose(np.linalg.norm(v, axis=1), 1.0, atol=1e-5)
    assert np.einsum("ij,ij->i", v, n).min() > -1e-5  # along the scalp or out of it, never into it


def test_scalp_reach_is_checked():
    with pytest.raises(GrowthError, match="scalp_reach"):
        GrowthConfig(scalp_reach=-1.0)
