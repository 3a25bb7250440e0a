"""The procedural hairstyle generator, on small settings (300 strands x 40 vertices)."""

from __future__ import annotations

import functools

import numpy as np
import pytest
from scipy.spatial import cKDTree

from hairsketch.core.bust import HAIRLINE, MAX_HAIRLINE_DROP, Bust, forehead_weight, hairline_azimuth
from hairsketch.core.frame import FULL
from hairsketch.strands.styles import FAMILIES, StyleError, generate_style
from hairsketch.strands.styles.families import sample_params
from hairsketch.strands.styles.families_v2 import ROOT_OFFSET, V1_FAMILIES
from hairsketch.strands.styles.groom import clip_to_box, first_crossing, resample_prefix

N_STRANDS, N_VERTICES = 300, 40
#: How deep any vertex but the root may sit inside the bust (world units, about 0.1 mm).
PENETRATION_TOL = 1e-4
#: Roots lie on the bust mesh to within this distance.
ROOT_TOL = 1e-4

REQUIRED = {
    "buzz", "pixie", "bob", "shoulder_straight", "long_straight", "long_wavy", "long_curly", "afro",
    "side_part", "middle_part", "bangs", "side_swept", "ponytail", "bun", "undercut", "mohawk", "asymmetric",
}  # fmt: skip


@functools.cache
def bust() -> Bust:
    return Bust.default()


@functools.cache
def style(family: str, seed: int = 0):
    return generate_style(family, seed, n_strands=N_STRANDS, n_vertices=N_VERTICES, bust=bust())


def _mesh_distance(points: np.ndarray) -> np.ndarray:
    """Unsigned distance (N,) from points to the bust mesh, over the 12 nearest faces."""
    import trimesh

    b = bust()
    tri = b.vertices[b.faces]
    _, near = cKDTree(tri.mean(1)).query(points, k=12)
    cand = tri[near.ravel()]
    q = np.repeat(np.asarray(points, np.float64), near.shape[1], axis=0)
    closest = trimesh.triangles.closest_point(cand, q)
    return np.linalg.norm(closest - q, axis=1).reshape(near.shape).min(1)


def test_all_required_families_exist():
    assert REQUIRED <= set(FAMILIES), sorted(REQUIRED - set(FAMILIES))
    for f in FAMILIES.values():
        assert f.summary and f.ranges
        assert 0 < f.length_range[0] < f.length_range[1]
        assert f.length_range[0] <= f.median_range[0] < f.median_range[1] <= f.length_range[1]


@pytest.mark.parametrize("family", sorted(FAMILIES))
def test_style_geometry(family):
    strands, params = style(family)
    assert len(strands) == N_STRANDS
    pts = strands.points.astype(np.float64)
    assert np.all(np.isfinite(pts)), "NaN or inf vertex"
    assert strands.counts.max() <= N_VERTICES and strands.counts.min() >= 2
    assert np.all(FULL.contains(pts)), "a vertex lies outside the volume box"

    roots = strands.roots.astype(np.float64)
    if family in V1_FAMILIES:
        assert np.all(bust().is_scalp(roots)), "a root is off the scalp"
        dist = _mesh_distance(roots)
        assert dist.max() <= ROOT_TOL, f"root {dist.max():.2e} from the bust surface"
    else:  # v2: a lower hairline, and roots up to ROOT_OFFSET off the scalp
        h = bust().sdf(roots)
        # a root moved up to ROOT_OFFSET along the scalp normal: its y moved as much at most, and
        # where the hairline steps (beside the ears) its azimuth by a few degrees
        az = hairline_azimuth(roots)
        knots = np.asarray(HAIRLINE)
        line = np.min([np.interp(az + d, knots[:, 0], knots[:, 1]) for d in np.linspace(-5, 5, 11)], axis=0)
        lowest = line - MAX_HAIRLINE_DROP * forehead_weight(az) - ROOT_OFFSET
        assert np.all(roots[:, 1] >= lowest), "a root is below the lowest hairline"
        assert h.min() >= -ROOT_TOL and h.max() <= ROOT_OFFSET + 1e-3, (h.min(), h.max())
        assert h.max() > 0.5 * ROOT_OFFSET, "roots do not leave the scalp"

    not_root = np.ones(len(pts), bool)
    not_root[strands.offsets[:-1]] = False
    depth = max(0.0, -float(bust().sdf(pts[not_root]).min()))
    assert depth <= PENETRATION_TOL, f"max penetration into the bust {depth:.2e} > {PENETRATION_TOL:.0e}"

    spec = FAMILIES[family]
    lengths = strands.lengths
    lo, hi = spec.length_range
    assert lengths.min() >= lo and lengths.max() <= hi, (
        f"{family}: lengths [{lengths.min():.4f}, {lengths.max():.4f}] outside {spec.length_range}"
    )
    med = float(np.median(lengths))
    assert spec.median_range[0] <= med <= spec.median_range[1], f"{family}: median {med:.4f}"

    assert params["family"] == family and params["seed"] == 0
    for name, (a, b) in spec.ranges.items():
        assert a <= params[name] <= b, f"{family}.{name} = {params[name]} outside [{a}, {b}]"


@pytest.mark.parametrize("family", ["long_wavy", "ponytail", "mohawk"])
def test_same_seed_same_style_bit_for_bit(family):
    a, pa = style(family)
    b, pb = generate_style(family, 0, n_strands=N_STRANDS, n_vertices=N_VERTICES, bust=bust())
    assert a.equals(b) and pa == pb
    c, pc = generate_style(family, 1, n_strands=N_STRANDS, n_vertices=N_VERTICES, bust=bust())
    assert not (a.n_points == c.n_points and np.array_equal(a.points, c.points))
    assert pa != pc


def test_families_differ_in_length():
    short = np.median(style("buzz")[0].lengths)
    long = np.median(style("long_straight")[0].lengths)
    assert long > 20 * short


def test_parameter_sampling_is_deterministic():
    spec = FAMILIES["bob"]
    a = sample_params(spec, np.random.default_rng(5))
    b = sample_params(spec, np.random.default_rng(5))
    assert a == b and set(a) == set(spec.ranges)


def test_bad_arguments_raise():
    with pytest.raises(StyleError, match="unknown hairstyle family"):
        generate_style("dreadlocks", 0, bust=bust())
    with pytest.raises(StyleError, match="seed"):
        generate_style("bob", -1, bust=bust())
    with pytest.raises(StyleError, match="n_strands"):
        generate_style("bob", 0, n_strands=0, bust=bust())
    with pytest.raises(StyleError, match="n_vertices"):
        generate_style("bob", 0, n_vertices=1, bust=bust())
    assert issubclass(StyleError, ValueError)


def test_clip_to_box_cuts_where_a_strand_leaves():
    y = np.linspace(1.5, 1.0, 11)  # crosses the box floor (y = 1.2235) between samples 5 and 6
    curve = np.column_stack([np.zeros(11), y, np.zeros(11)])[None]
    s = clip_to_box(curve)
    assert s.counts[0] == 7
    assert abs(s.points[-1, 1] - FULL.lo[1]) < 1e-4 and FULL.contains(s.points).all()


def test_resample_prefix_and_first_crossing():
    curve = np.column_stack([np.linspace(0, 1, 11), np.zeros(11), np.zeros(11)])[None]
    r = resample_prefix(curve, np.array([0.5]), 6)
    assert np.allclose(r[0, :, 0], np.linspace(0, 0.5, 6))
    vals = np.array([[1.0, 0.5, -0.5, -1.0]])
    assert np.isclose(first_crossing(vals, np.ones_like(vals, bool))[0], 1.5)
