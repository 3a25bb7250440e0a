import numpy as np
import pytest
import trimesh

from hairsketch.core.frame import FULL
from hairsketch.core.zbuffer import interpolate, mesh_fragments, rasterize_mesh


def _tri(z, dx=0.0):
    c = FULL.center
    return np.array(
        [[c[0] - 0.1 + dx, c[1] - 0.1, z], [c[0] + 0.1 + dx, c[1] - 0.1, z], [c[0] + dx, c[1] + 0.1, z]]
    )


def test_front_triangle_wins_whatever_the_order():
    v = np.concatenate([_tri(0.05), _tri(-0.02, dx=0.03)])
    for faces in ([[0, 1, 2], [3, 4, 5]], [[3, 4, 5], [0, 1, 2]]):
        r = rasterize_mesh(v, np.array(faces), 64)
        both = r.face_id >= 0
        assert both.sum() > 100
        front = np.flatnonzero(np.array(faces)[:, 0] == 0)[0]
        overlap = (r.face_id == front) & np.isclose(r.z, 0.05)
        assert overlap.sum() > 0.5 * both.sum()
        assert np.all(r.z[both] <= 0.05 + 1e-12)
        assert np.all(np.isneginf(r.z[~both])) and np.all(r.face_id[~both] == -1)


def test_empty_mesh_gives_nothing():
    z, face_id, bary = rasterize_mesh(np.zeros((0, 3)), np.zeros((0, 3), int), 32)
    assert z.shape == (32, 32) and np.all(np.isneginf(z))
    assert np.all(face_id == -1) and np.all(bary == 0)


def test_coverage_matches_area_and_barycentrics_interpolate_depth():
    v = np.array([[-0.2, 1.4, 0.0], [0.2, 1.45, 0.1], [0.0, 1.8, -0.1]])
    f = np.array([[0, 1, 2]])
    size = 128
    r = rasterize_mesh(v, f, size)
    px = (FULL.hi[0] - FULL.lo[0]) / size
    area = 0.5 * abs(np.cross(v[1] - v[0], v[2] - v[0])[2]) / px**2
    assert abs((r.face_id == 0).sum() - area) < 0.03 * area
    hit = r.face_id == 0
    assert np.allclose(r.bary[hit].sum(axis=1), 1.0)
    assert np.allclose(interpolate(r, f, v[:, 2])[hit], r.z[hit])
    assert np.all(interpolate(r, f, v)[~hit] == 0)


def test_shared_edges_are_owned_once():
    # a 4 x 4 grid of squares whose vertices sit exactly on samples
    ys, xs = np.mgrid[0:5, 0:5]
    xy = np.stack([xs.ravel(), ys.ravel()], axis=1).astype(float)
    faces = []
    for i in range(4):
        for j in range(4):
            a = i * 5 + j
            faces += [[a, a + 1, a + 6], [a, a + 6, a + 5]]
    sample, *_ = mesh_fragments(xy, np.zeros(25), np.array(faces), 5, 5)
    counts = np.bincount(sample, minlength=25).reshape(5, 5)
    assert np.all(counts <= 1)
    assert np.all(counts[1:, 1:] == 1)  # the interior and one side of the boundary


def test_closed_mesh_columns_cross_an_even_number_of_times():
    m = trimesh.creation.icosphere(subdivisions=3, radius=0.2)
    v = m.vertices + FULL.center
    lattice = FULL.world_to_pixel(v, 97) - 0.5
    sample, *_ = mesh_fragments(lattice, v[:, 2], m.faces, 97, 97)
    counts = np.bincount(sample, minlength=97 * 97)
    assert counts.max() == 2 and np.all(counts % 2 == 0) and counts.sum() > 1000


def test_backface_culling_keeps_the_depth_of_a_closed_mesh():
    m = trimesh.creation.icosphere(subdivisions=3, radius=0.2)
    v = m.vertices + FULL.center
    a = rasterize_mesh(v, m.faces, 64)
    b = rasterize_mesh(v, m.faces, 64, cull_backfaces=True)
    assert np.array_equal(a.z, b.z) and np.array_equal(a.face_id, b.face_id)
    assert np.isclose(a.z.max(), FULL.center[2] + 0.2, atol=0.01)


def test_bad_arguments():
    with pytest.raises(ValueError, match="size"):
        rasterize_mesh(np.zeros((3, 3)), np.array([[0, 1, 2]]), 0)
    with pytest.raises(ValueError, match="vertices"):
        rasterize_mesh(np.zeros((3, 3)), np.array([[0, 1, 5]]), 16)
