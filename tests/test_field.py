import numpy as np
import pytest
import scipy.io
import torch

from hairsketch.core.field import (
    FORMAT,
    FieldFileError,
    FieldSampler,
    OrientationField,
    sample_field,
)
from hairsketch.core.frame import FULL, HALF
from hairsketch.core.strands import Strands


def random_field(box=HALF, seed=0, density=1.0):
    rng = np.random.default_rng(seed)
    f = rng.normal(size=(3, *box.grid_shape)).astype(np.float32)
    return f * (rng.random(box.grid_shape) < density) if density < 1 else f


# -- sampling -----------------------------------------------------------------------
def test_linear_field_is_reproduced_at_interior_points():
    box = HALF
    A = np.array([[0.5, -1.0, 2.0], [1.5, 0.25, -0.5], [-2.0, 1.0, 0.75]])
    b = np.array([0.1, -0.2, 0.3])
    centres = box.cell_centers()  # (D, H, W, 3)
    field = np.moveaxis(centres @ A.T + b, -1, 0).astype(np.float32)
    rng = np.random.default_rng(1)
    # interior: between the outermost cell centres (beyond them the field fades to zero)
    g = rng.uniform(0, np.array(box.grid_shape) - 1, size=(2000, 3))
    p = box.grid_to_world(g)
    got = sample_field(field, p, box)
    assert got.shape == (2000, 3) and got.dtype == np.float32
    np.testing.assert_allclose(got, p @ A.T + b, atol=2e-5)


def test_cell_centres_return_the_cell_values():
    field = random_field()
    rng = np.random.default_rng(2)
    cells = rng.integers(0, HALF.grid_shape, size=(500, 3))
    got = sample_field(field, HALF.grid_to_world(cells.astype(float)), HALF)
    want = field[:, cells[:, 0], cells[:, 1], cells[:, 2]].T
    np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-7)


def test_matches_torch_grid_sample_with_zero_padding():
    field = random_field()
    rng = np.random.default_rng(3)
    p = HALF.lo + rng.random((3000, 3)) * (HALF.hi - HALF.lo)
    got = sample_field(field, p, HALF)
    g = HALF.world_to_grid(p)  # (d, h, w); grid_sample wants (x=w, y=h, z=d) in [-1, 1]
    n = np.array(HALF.grid_shape, dtype=float)
    norm = (2 * g / (n - 1) - 1)[:, ::-1].copy()
    ref = torch.nn.functional.grid_sample(
        torch.from_numpy(field)[None],
        torch.from_numpy(norm).float().view(1, 1, 1, -1, 3),
        align_corners=True,
        padding_mode="zeros",
    )[0, :, 0, 0].T.numpy()
    np.testing.assert_allclose(got, ref, atol=2e-5)


def test_zero_outside_the_box_and_fading_at_the_faces():
    field = np.ones((3, *HALF.grid_shape), dtype=np.float32)
    c = HALF.center
    outside = np.array([HALF.lo - 1e-4, HALF.hi + 1e-4, [c[0], HALF.hi[1] + 0.01, c[2]], [np.nan, 0, 0]])
    np.testing.assert_array_equal(sample_field(field, outside, HALF), 0.0)
    # on the x_min face, half way between the padding and the first cell centre
    face = np.array([[HALF.lo[0], c[1], c[2]]])
    np.testing.assert_allclose(sample_field(field, face, HALF), 0.5, atol=1e-5)
    np.testing.assert_allclose(sample_field(field, c[None], HALF), 1.0)


def test_sampler_shapes_and_errors():
    field = random_field()
    sampler = FieldSampler(field)  # box found from the grid
    assert sampler.box == HALF
    p = HALF.lo + np.random.default_rng(4).random((4, 5, 3)) * (HALF.hi - HALF.lo)
    got = sampler(p)
    assert got.shape == (4, 5, 3)
    np.testing.assert_array_equal(got.reshape(-1, 3), sample_field(field, p.reshape(-1, 3), HALF))
    assert sampler(np.zeros((0, 3))).shape == (0, 3)
    with pytest.raises(ValueError, match="points"):
        sampler(np.zeros((5, 2)))
    with pytest.raises(ValueError, match="shape"):
        FieldSampler(field[:2])
    with pytest.raises(ValueError, match="box"):
        FieldSampler(field, FULL)


# -- OrientationField -----------------------------------------------------------------
def test_field_object_basics():
    data = random_field() * 0.6
    f = OrientationField(data)
    assert f.box == HALF and f.shape == (3, *HALF.grid_shape)
    assert not f.data.flags.writeable and f.data is not data
    np.testing.assert_array_equal(f.occupancy, np.sum(data.astype(np.float64) ** 2, axis=0) >= 0.5)
    assert 0 < f.occupancy.sum() < f.occupancy.size
    p = HALF.grid_to_world(np.array([[3.0, 4.0, 5.0]]))
    np.testing.assert_allclose(f.sample(p)[0], data[:, 3, 4, 5], atol=1e-6)
    assert OrientationField.zeros(FULL).box == FULL
    line = Strands.from_list([HALF.grid_to_world(np.array([[10.2, 10.3, 5.1], [10.2, 10.3, 30.7]]))])
    g = OrientationField.from_strands(line, HALF)
    assert g.occupancy.sum() == 27 and np.allclose(g.data[:, 10, 10, 20], [1, 0, 0])


def test_field_rejects_bad_arrays():
    with pytest.raises(ValueError, match="shape"):
        OrientationField(np.zeros((2, *HALF.grid_shape)))
    with pytest.raises(ValueError, match="neither full"):
        OrientationField(np.zeros((3, 10, 10, 10)))
    bad = random_field()
    bad[1, 2, 3, 4] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        OrientationField(bad)


@pytest.mark.parametrize("box", [FULL, HALF], ids=["full", "half"])
def test_npz_round_trip_is_bit_exact(tmp_path, box):
    f = OrientationField(random_field(box, density=0.01))  # sparse, like hair
    path = tmp_path / "field.npz"
    f.save(path)
    g = OrientationField.load(path)
    assert g.equals(f) and g.data.dtype == np.float32 and g.box == box


def write_npz(path, **arrays):
    with open(path, "wb") as fh:
        np.savez(fh, **arrays)


def test_npz_bad_files(tmp_path):
    data = random_field()
    good = {"format": np.array(FORMAT), "version": np.array(1), "data": data}
    cases = {
        "missing": None,
        "not_zip": b"hello",
        "no_data": {k: v for k, v in good.items() if k != "data"},
        "tag": {**good, "format": np.array("something.else")},
        "version": {**good, "version": np.array(99)},
        "dtype": {**good, "data": data.astype(np.float64)},
        "shape": {**good, "data": data[:, :5]},
        "nan": {**good, "data": np.where(data > 2, np.nan, data).astype(np.float32)},
    }
    messages = {
        "missing": "no such file",
        "not_zip": "not a hairsketch field",
        "no_data": "missing",
        "tag": "format",
        "version": "version 99",
        "dtype": "float32",
        "shape": "neither full",
        "nan": "NaN",
    }
    for name, content in cases.items():
        path = tmp_path / f"{name}.npz"
        if isinstance(content, bytes):
            path.write_bytes(content)
        elif content is not None:
            write_npz(path, **content)
        with pytest.raises(FieldFileError, match=messages[name]) as err:
            OrientationField.load(path)
        assert str(path) in str(err.value)
        assert isinstance(err.value, ValueError)


# -- .mat ---------------------------------------------------------------------------
@pytest.mark.parametrize("box", [FULL, HALF], ids=["full", "half"])
def test_mat_round_trip_is_bit_exact(tmp_path, box):
    f = OrientationField(random_field(box, density=0.01))
    f.to_mat(tmp_path / "Ori.mat")
    assert OrientationField.from_mat(tmp_path / "Ori.mat").equals(f)


def test_mat_layout_matches_neuralhdhair(tmp_path):
    D, H, W = FULL.grid_shape
    data = np.zeros((3, D, H, W), dtype=np.float32)
    d, h, w = 10, 40, 70  # near the back (small z), upper half, right of centre
    data[:, d, h, w] = [0.6, 0.0, 0.8]
    OrientationField(data).to_mat(tmp_path / "Ori_gt.mat")
    ori = scipy.io.loadmat(tmp_path / "Ori_gt.mat")["Ori"]
    assert ori.shape == (128, 128, 288)
    # documented mapping: Ori[h, w, c * D + (D - 1 - d)] = data[c, d, h, w]
    np.testing.assert_array_equal(
        ori[h, w, [0 * D + 85, 1 * D + 85, 2 * D + 85]], np.float32([0.6, 0.0, 0.8])
    )
    assert np.count_nonzero(ori) == 2
    # NeuralHDHair's loader (get_ground_truth_3D_ori) and its point transform
    theirs = ori.reshape(H, W, 3, -1).transpose([0, 1, 3, 2]).transpose(2, 0, 1, 3) * np.array([1, -1, -1])
    p = FULL.grid_to_world(np.array([d, h, w], dtype=float))  # the voxel centre, world
    x, y, z = (p - FULL.lo) * np.array([1, -1, -1]) / FULL.cell + np.array([0, 128, 96])
    vox = theirs[int(z), int(y), int(x)]
    # they hold the direction in their index axes (x, -y, -z)
    np.testing.assert_allclose(vox, [0.6, 0.0, -0.8], rtol=1e-6)
    assert np.count_nonzero(np.linalg.norm(theirs, axis=-1)) == 1


def test_mat_bad_files(tmp_path):
    junk = tmp_path / "junk.mat"
    junk.write_bytes(b"not a mat file at all" * 10)
    with pytest.raises(FieldFileError, match="not a readable"):
        OrientationField.from_mat(junk)
    with pytest.raises(FieldFileError, match="no such file"):
        OrientationField.from_mat(tmp_path / "absent.mat")
    scipy.io.savemat(tmp_path / "other.mat", {"Occ": np.zeros((4, 4))})
    with pytest.raises(FieldFileError, match="no variable 'Ori'.*Occ"):
        OrientationField.from_mat(tmp_path / "other.mat")
    scipy.io.savemat(tmp_path / "shape.mat", {"Ori": np.zeros((128, 128, 96))})
    with pytest.raises(FieldFileError, match="128 x 128 x 96"):
        OrientationField.from_mat(tmp_path / "shape.mat")
    nan = np.zeros((64, 64, 144))
    nan[0, 0, 0] = np.nan
    scipy.io.savemat(tmp_path / "nan.mat", {"Ori": nan})
    with pytest.raises(FieldFileError, match="NaN"):
        OrientationField.from_mat(tmp_path / "nan.mat")
