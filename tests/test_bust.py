import numpy as np
import pytest
import trimesh
from scipy.spatial import cKDTree

from hairsketch.core.bust import Bust, BustError, scalp_mask
from hairsketch.core.bust_shape import CACHE_PATH, build_bust_mesh
from hairsketch.core.frame import FULL, Box, View
from hairsketch.core.mesher import closest_points_on_triangles, mesh_sdf_grid, surface_nets


@pytest.fixture(scope="module")
def roots(bust):
    return bust.scalp_roots(4000, seed=0)


def _distance_to_mesh(bust, points, k=16):
    """Exact distance from points to the mesh, over the k faces with the nearest centroids."""
    tri = bust.vertices[bust.faces]
    _, cand = cKDTree(tri.mean(axis=1)).query(points, k=k)
    best = np.full(len(points), np.inf)
    for j in range(k):
        t = tri[cand[:, j]]
        q = closest_points_on_triangles(points, t[:, 0], t[:, 1], t[:, 2])
        best = np.minimum(best, np.linalg.norm(q - points, axis=1))
    return best


# -- the mesh -----------------------------------------------------------------------
def test_default_bust_is_a_closed_outward_mesh(bust):
    m = trimesh.Trimesh(bust.vertices, bust.faces, process=False)
    assert m.is_watertight and m.is_winding_consistent
    assert m.volume > 0.02 and m.euler_number == 2
    assert 20_000 <= len(bust.faces) <= 60_000


def test_dimensions_match_the_reference_bust(bust):
    v = bust.vertices
    assert abs(v[:, 1].max() - 1.887) < 0.003
    ears = v[(v[:, 1] > 1.68) & (v[:, 1] < 1.79)]
    assert abs(ears[:, 0].min() + 0.116) < 0.004 and abs(ears[:, 0].max() - 0.114) < 0.004
    tip = v[np.argmax(v[:, 2])]
    assert np.linalg.norm(tip - [0.0, 1.70, 0.137]) < 0.004
    assert abs(v[v[:, 1] > 1.65][:, 2].min() + 0.12) < 0.004
    neck = v[np.abs(v[:, 1] - 1.548) < 0.004]
    assert 0.05 < neck[:, 0].max() < 0.09  # a neck, not shoulders, at the reference cut
    shoulders = v[(v[:, 1] > 1.38) & (v[:, 1] < 1.48)]
    assert 0.21 < shoulders[:, 0].max() < 0.25
    assert v[:, 1].min() - FULL.lo[1] < FULL.cell
    assert np.all(v[:, [0, 2]] > FULL.lo[[0, 2]]) and np.all(v[:, [0, 2]] < FULL.hi[[0, 2]])


def test_cached_mesh_is_reproducible():
    v, f = build_bust_mesh()
    data = np.load(CACHE_PATH)
    assert abs(len(data["faces"]) - len(f)) <= 0.001 * len(f)
    d, _ = cKDTree(data["vertices"]).query(v)
    assert np.quantile(d, 0.999) < 1e-5 and d.max() < 0.005  # float32 storage, libm noise
    assert CACHE_PATH.stat().st_size < 2_000_000


def test_surface_nets_sphere():
    xs = np.linspace(-1.2, 1.2, 41)
    g = np.stack(np.meshgrid(xs, xs, xs, indexing="ij"), axis=-1)
    v, f = surface_nets(np.linalg.norm(g, axis=-1) - 1.0, xs, xs, xs)
    m = trimesh.Trimesh(v, f, process=False)
    assert m.is_watertight and m.is_winding_consistent
    assert abs(m.volume - 4 / 3 * np.pi) < 0.05
    with pytest.raises(ValueError, match="boundary"):
        surface_nets(np.linalg.norm(g, axis=-1) - 2.0, xs, xs, xs)


def test_mesh_sdf_grid_of_a_sphere():
    m = trimesh.creation.icosphere(subdivisions=4, radius=0.1)
    c = np.array([0.0, 1.6, 0.0])
    grid = Box((-0.15, 1.45, -0.15), 0.01, (30, 30, 30))
    sdf = mesh_sdf_grid(m.vertices + c, m.faces, grid)
    true = np.linalg.norm(grid.cell_centers() - c, axis=-1) - 0.1
    err = np.abs(sdf - true)
    assert err[np.abs(true) < 0.02].max() < 3e-4  # exact within the band (two cells)
    assert err.max() < 0.004 and np.all(err < 0.08 * np.abs(true) + 3e-4)
    assert np.array_equal(sdf < 0, true < 0)


# -- distance -------------------------------------------------------------------------
def test_sdf_sign(bust):
    inside = np.array([[0, 1.75, 0.0], [0, 1.55, -0.02], [0, 1.35, -0.01], [0.2, 1.3, -0.03]])
    outside = np.array([[0, 1.95, 0.0], [0, 1.70, 0.2], [0, 1.75, -0.2], [0.5, 1.5, 0.0], [3.0, 0.0, 2.0]])
    assert np.all(bust.sdf(inside) < -0.02)
    assert np.all(bust.sdf(outside) > 0.02)
    assert abs(bust.sdf(np.array([0.0, 2.0, -0.01])) - (2.0 - 1.887)) < 0.005
    assert bust.sdf(np.zeros((2, 5, 3))).shape == (2, 5)


def test_sdf_is_the_distance_near_the_surface(bust, roots):
    r, n = roots
    rng = np.random.default_rng(0)
    v = bust.vertices[rng.integers(0, len(bust.vertices), 2000)]
    vn = bust.vertex_normals[rng.integers(0, len(bust.vertices), 2000)]
    base = np.concatenate([r.astype(np.float64), v])
    nrm = np.concatenate([n.astype(np.float64), vn])
    for off in (0.002, 0.006):
        p = base[: len(r)] + off * nrm[: len(r)]
        assert np.quantile(np.abs(bust.sdf(p) - off), 0.99) < 0.001
    p = base + 0.004 * nrm * rng.choice([-1, 1], (len(base), 1))
    err = np.abs(np.abs(bust.sdf(p)) - _distance_to_mesh(bust, p))
    assert np.mean(err) < 3e-4 and np.quantile(err, 0.99) < 0.0015


def test_sdf_gradient_is_the_outward_normal(bust, roots):
    r, n = roots
    g = bust.sdf_gradient(r.astype(np.float64) + 0.003 * n)
    assert np.allclose(np.linalg.norm(g, axis=1), 1.0)
    assert np.quantile(np.sum(g * n, axis=1), 0.01) > 0.95


def test_project_out(bust):
    p = np.array([[0, 1.75, 0.0], [0.0, 1.80, 0.09], [0.05, 1.85, 0.0], [0.0, 2.0, 0.0]], np.float32)
    q = bust.project_out(p, 0.004)
    assert q.dtype == np.float32 and q.shape == p.shape
    d = bust.sdf(q)
    assert np.all(np.abs(d[:3] - 0.004) < 0.001)
    assert np.array_equal(q[3], p[3])  # already farther than the offset


# -- scalp ------------------------------------------------------------------------------
def test_hairline_rule():
    scalp = [[0, 1.887, 0.0], [0.0, 1.85, 0.09], [0.085, 1.72, 0.02], [0.0, 1.64, -0.10], [0.09, 1.8, -0.03]]
    not_scalp = [
        [0.0, 1.75, 0.12],  # face
        [0.0, 1.80, 0.10],  # forehead below the hairline
        [0.11, 1.73, -0.014],  # ear
        [0.0, 1.60, -0.08],  # neck below the nape
        [0.5, 1.90, 0.0],  # outside the head region
    ]
    assert scalp_mask(np.array(scalp)).all()
    assert not scalp_mask(np.array(not_scalp)).any()


def test_roots_on_scalp_surface_and_spread(bust, roots):
    r, n = roots
    assert r.shape == (4000, 3) and n.shape == (4000, 3)
    assert r.dtype == np.float32 and n.dtype == np.float32
    assert _distance_to_mesh(bust, r.astype(np.float64)).max() < 1e-4
    assert scalp_mask(r).all() and bust.is_scalp(r, tol=0.002).all()
    face = (np.abs(r[:, 0]) < 0.06) & (r[:, 2] > 0.06) & (r[:, 1] < 1.82)
    assert not face.any()
    assert np.allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-5)
    assert np.all(bust.sdf(r + 0.004 * n) > 0.002)
    # blue noise: every root keeps away from the others
    area = bust.scalp_area()
    d, _ = cKDTree(r).query(r, k=2)
    assert d[:, 1].min() / np.sqrt(2 * area / (np.sqrt(3) * len(r))) > 0.6
    # and the roots cover the whole scalp (top, back, both sides)
    assert r[:, 1].max() > 1.87 and r[:, 2].min() < -0.1 and r[:, 0].min() < -0.08 and r[:, 0].max() > 0.08


def test_roots_are_deterministic(bust):
    a = bust.scalp_roots(500, seed=3)
    b = bust.scalp_roots(500, seed=3)
    c = bust.scalp_roots(500, seed=4)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    assert not np.array_equal(a[0], c[0])
    with pytest.raises(ValueError):
        bust.scalp_roots(0)


# -- depth ---------------------------------------------------------------------------------
def test_depth_map(bust):
    d = bust.depth_map()
    assert d.shape == (128, 128) and d.dtype == np.float32
    z = bust.front_z()
    hit = np.isfinite(z)
    assert np.all(d[~hit] == 0) and np.all((d[hit] > 0) & (d[hit] <= 1))
    assert d[0, 0] == 0 and d[0, -1] == 0 and 0.2 < hit.mean() < 0.6
    assert np.allclose(d[hit], FULL.normalize_depth(z[hit]))

    def at(x, y):
        u, v = FULL.world_to_pixel(np.array([x, y, 0.0])).astype(int)
        return d[v, u]

    assert at(0.0, 1.70) > at(0.06, 1.70) > 0  # the nose is nearer than the cheek


def test_rotated_view_changes_the_silhouette(bust):
    front = bust.depth_map() > 0
    side = bust.depth_map(View(yaw=90)) > 0
    assert np.mean(front != side) > 0.05
    big = bust.depth_map(size=256)
    assert big.shape == (256, 256)


# -- files -------------------------------------------------------------------------------
def test_obj_round_trip(bust, tmp_path):
    path = tmp_path / "bust.obj"
    trimesh.Trimesh(bust.vertices, bust.faces, process=False).export(path)
    loaded = Bust.from_obj(path)
    assert len(loaded.faces) == len(bust.faces)
    r, n = loaded.scalp_roots(1000, seed=1)
    assert scalp_mask(r).all()
    assert np.abs(bust.sdf(r)).max() < 1e-3
    assert np.all(bust.sdf(r + 0.004 * n) > 0.002)


def test_damaged_obj_files_fail_clearly(bust, tmp_path):
    good = tmp_path / "good.obj"
    trimesh.Trimesh(bust.vertices, bust.faces, process=False).export(good)
    holes = tmp_path / "holes.obj"
    trimesh.Trimesh(bust.vertices, bust.faces[50:], process=False).export(holes)
    cut = tmp_path / "cut.obj"
    cut.write_text(good.read_text()[:50_000])
    junk = tmp_path / "junk.obj"
    junk.write_bytes(bytes(range(256)) * 8)
    away = tmp_path / "away.obj"
    trimesh.Trimesh(bust.vertices + [0.0, -1.0, 0.0], bust.faces, process=False).export(away)
    cases = {holes: "watertight", cut: "OBJ", junk: "OBJ", away: "scalp", tmp_path / "none.obj": "no such"}
    for path, words in cases.items():
        with pytest.raises(BustError, match=words) as info:
            Bust.from_obj(path)
        assert str(path) in str(info.value) and isinstance(info.value, ValueError)


def test_bad_arrays():
    m = trimesh.creation.icosphere(subdivisions=2, radius=0.1)
    with pytest.raises(BustError, match="inward"):
        Bust(m.vertices, m.faces[:, ::-1])
    with pytest.raises(BustError, match="watertight"):
        Bust(m.vertices, m.faces[1:])
    with pytest.raises(BustError, match="exist"):
        Bust(m.vertices, m.faces + len(m.vertices))


def test_closed_check_refuses_open_doubled_and_flipped_meshes():
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
    f = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])  # a tetrahedron, outward
    Bust(v, f)  # closed: accepted
    with pytest.raises(BustError, match=r"not watertight \(3 open edges\)"):
        Bust(v, f[:3])
    # the same surface twice over: each directed edge twice
    with pytest.raises(BustError, match="non-manifold or inconsistently wound"):
        Bust(v, np.concatenate([f, f]))
    with pytest.raises(BustError, match="non-manifold or inconsistently wound"):
        Bust(v, np.concatenate([f[:3], f[3:, ::-1]]))
    # two tetrahedra sharing the edge 0-1: that edge in 4 faces
    v2 = np.concatenate([v, [[0.5, -1, 0], [0.5, -1, -1]]])
    g = np.array([[0, 1, 4], [0, 4, 5], [0, 5, 1], [1, 5, 4]])
    with pytest.raises(BustError, match="non-manifold or inconsistently wound"):
        Bust(v2, np.concatenate([f, g]))
