"""The 3D orientation field: trilinear sampling, the ``OrientationField`` class, files.

A field is ``(3, D, H, W)`` float32 over a canonical box (``FULL`` or
``HALF``), channels the world x, y, z of the root-to-tip direction (see
docs/CONVENTIONS.md).

**Sampling** is trilinear between cell centres, the field extended by zero
beyond its outer cells, and exactly zero for points outside the box (or
NaN): between the outermost cell centres and the box faces the value fades
toward zero.

**Files.** ``.npz`` (our own): keys ``format`` = ``"hairsketch.field"``,
``version`` = 1, ``data`` = the (3, D, H, W) float32 array, as is.

``.mat`` (Hair-GAN / NeuralHDHair, variable ``Ori``), for a field with D
depth cells::

    Ori[h, w, c * D + k] = data[c, D - 1 - k, h, w]        (0-based; 128 x 128 x 288 full)

- ``h``: row, 0 at the top (y max), as ours; ``w``: column, 0 at x min, as ours;
- ``k``: depth slice, **0 at the front** (z max, toward the camera), the
  reverse of our ``d``;
- the 288 axis is **component-major**: slices 0-95 hold x, 96-191 y,
  192-287 z; the values are world components (x right, y up, z toward the
  face), not flipped.

This is what NeuralHDHair's loader implies (``Code/Tools/utils.py``,
``get_ground_truth_3D_ori``): ``reshape(H, W, 3, 96)`` then transpose to
``(96, H, W, 3)`` and multiply by ``(1, -1, -1)`` for ``Ori_gt.mat``; the
sign flip turns world directions into the index directions of its grid,
whose points it places at ``w = (x - x0) / cell``, ``h = 128 - (y - y0) / cell``,
``k = 96 - (z - z0) / cell`` (its ``transform``), with our box's origin and
cell. Its writer ``save_ori_as_mat`` is the exact inverse. (It reads a file
named ``Ori3D.mat``, when present, without the sign flip; we follow the
``Ori_gt.mat`` convention above.) ``to_mat`` writes float32 (MATLAB single);
``from_mat`` accepts any real type. Half fields use the same layout at
64 x 64 x 144.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hairsketch.core.frame import FULL, HALF, Box, box_for_grid
from hairsketch.fileio import atomic_write

__all__ = [
    "FORMAT",
    "VERSION",
    "FieldFileError",
    "FieldSampler",
    "OCCUPIED",
    "OrientationField",
    "sample_field",
]

FORMAT = "hairsketch.field"
VERSION = 1
#: Points per chunk of the sampler; keeps its temporaries in cache.
_CHUNK = 16384


#: A cell holds hair when ``|v|^2`` reaches this (paper §4.3).
OCCUPIED = 0.5


class FieldFileError(ValueError):
    """A field file that cannot be read: missing, malformed, over budget, or holding a bad array.

    ``FieldFileError(path, problem)``: ``str(err)`` is ``"{path}: {problem}"``, both attributes;
    ``FieldFileError(message)`` (older form) keeps the message whole.
    """

    def __init__(self, path, problem: str | None = None):
        if problem is None:
            self.path, self.problem = None, str(path)
            super().__init__(self.problem)
        else:
            self.path, self.problem = str(path), problem
            super().__init__(f"{self.path}: {problem}")

    def __str__(self) -> str:
        return self.problem if self.path is None else f"{self.path}: {self.problem}"

    def __reduce__(self):
        return (type(self), (self.path, self.problem) if self.path is not None else (self.problem,))


# -- trilinear sampling ----------------------------------------------------
class FieldSampler:
    """Trilinear sampling of one field, prepared once for many calls (the growth hot path).

    field : (3, D, H, W) float, world components
    box : the field's box; found from the grid shape when omitted

    The field is stored padded by one zero cell on every side, channel-last
    and 4 floats wide (16 bytes, gathered as one complex128), so a sample
    gathers its 8 corners with no bounds checks. Plain numpy, one thread:
    on a shared 2-core machine torch's threads oversubscribe and run slower.
    """

    def __init__(self, field: np.ndarray, box: Box | None = None):
        f = np.asarray(field, dtype=np.float32)
        if f.ndim != 4 or f.shape[0] != 3:
            raise ValueError(f"a field must have shape (3, D, H, W), got {f.shape}")
        box = box_for_grid(f.shape[1:]) if box is None else box
        if tuple(f.shape[1:]) != box.grid_shape:
            raise ValueError(f"field grid {f.shape[1:]} does not match the box grid {box.grid_shape}")
        D, H, W = box.grid_shape
        table = np.zeros((D + 2, H + 2, W + 2, 4), dtype=np.float32)
        table[1:-1, 1:-1, 1:-1, :3] = np.moveaxis(f, 0, -1)
        self._table = table.reshape(-1, 4).view(np.complex128).ravel()
        sh, sd = W + 2, (H + 2) * (W + 2)
        self._strides = (sd, sh, 1)
        self._offsets = np.array([0, 1, sh, sh + 1, sd, sd + 1, sd + sh, sd + sh + 1])
        # world -> padded grid (d + 1, h + 1, w + 1), linearized about the box centre;
        # float64 up to the split into cell and fraction, so cell centres sample exactly
        c = box.center
        g_c = box.world_to_grid(c)
        self._jac = np.stack([box.world_to_grid(c + e) - g_c for e in np.eye(3)])  # (world, grid)
        self._center = c
        self._g0 = g_c + 1.0
        # inside the box: grid in [-0.5, n - 0.5), padded grid in [0.5, n + 0.5)
        self._upper = np.array([D, H, W]) + 0.5
        self.box = box

    def __call__(self, points: np.ndarray) -> np.ndarray:
        """points : (..., 3) world; returns (..., 3) float32 sampled directions."""
        p = np.asarray(points)
        if p.shape[-1:] != (3,):
            raise ValueError(f"points must have shape (..., 3), got {p.shape}")
        lead = p.shape[:-1]
        p = p.reshape(-1, 3)
        out = np.empty((3, len(p)), dtype=np.float32)
        corners = np.empty((8, min(_CHUNK, len(p))), dtype=np.complex128)
        for s in range(0, len(p), _CHUNK):
            self._chunk(p[s : s + _CHUNK], out[:, s : s + _CHUNK], corners)
        return np.ascontiguousarray(out.T).reshape(*lead, 3)

    def _chunk(self, p: np.ndarray, out: np.ndarray, corners: np.ndarray) -> None:
        m = len(p)
        rel = [p[:, i].astype(np.float64) - self._center[i] for i in range(3)]
        inside = np.ones(m, dtype=bool)
        g = []
        for k in range(3):  # the box is axis-aligned: skip the zero terms of the map
            gk = np.full(m, self._g0[k])
            for i in np.flatnonzero(self._jac[:, k]):
                gk += rel[i] * self._jac[i, k]
            inside &= (gk >= 0.5) & (gk < self._upper[k])
            g.append(gk)
        base = np.zeros(m, dtype=np.int64)
        frac = []
        for k, gk in enumerate(g):
            gk[~inside] = 0.0  # corner (0, 0, 0) is padding: samples to exactly 0 (NaN too)
            f = np.floor(gk)
            frac.append((gk - f).astype(np.float32))
            base += f.astype(np.int64) * self._strides[k]
        z, y, x = frac
        z0, y0, x0 = 1.0 - z, 1.0 - y, 1.0 - x
        weights = [wzy * wx for wzy in (z0 * y0, z0 * y, z * y0, z * y) for wx in (x0, x)]
        for k in range(8):
            np.take(self._table, base + self._offsets[k], out=corners[k, :m])
        values = corners[:, :m].view(np.float32).reshape(8, m, 4)
        tmp = np.empty(m, dtype=np.float32)
        for c in range(3):
            np.multiply(values[0, :, c], weights[0], out=out[c])
            for k in range(1, 8):
                np.multiply(values[k, :, c], weights[k], out=tmp)
                out[c] += tmp


def sample_field(field: np.ndarray, points: np.ndarray, box: Box | None = None) -> np.ndarray:
    """Trilinear samples (..., 3) float32 of ``field`` (3, D, H, W) at world ``points`` (..., 3).

    For many calls on one field use :class:`FieldSampler` (or ``OrientationField.sample``).
    """
    return FieldSampler(field, box)(points)


# -- the field object --------------------------------------------------------
class OrientationField:
    """A 3D orientation field over a canonical box.

    data : (3, D, H, W) float32, read-only, finite; the box is found from its grid
    """

    __slots__ = ("data", "box", "_cache")

    def __init__(self, data: np.ndarray):
        a = np.asarray(data)
        if a.ndim != 4 or a.shape[0] != 3:
            raise ValueError(f"a field must have shape (3, D, H, W), got {a.shape}")
        if not np.issubdtype(a.dtype, np.floating):
            raise ValueError(f"a field must hold floats, got {a.dtype}")
        box = box_for_grid(a.shape[1:])
        a = np.array(a, dtype=np.float32, order="C")  # own copy
        if not np.isfinite(a).all():
            bad = int(np.count_nonzero(~np.isfinite(a)))
            raise ValueError(f"a field must be finite; {bad} values are NaN or infinite")
        a.flags.writeable = False
        self.data, self.box = a, box
        self._cache: dict = {}

    @classmethod
    def zeros(cls, box: Box = FULL) -> OrientationField:
        return cls(np.zeros((3, *box.grid_shape), dtype=np.float32))

    @classmethod
    def from_strands(cls, strands, box: Box = FULL) -> OrientationField:
        """Voxelize strands (see :func:`hairsketch.core.raster.voxelize`)."""
        from hairsketch.core.raster import voxelize

        return cls(voxelize(strands, box))

    @property
    def shape(self) -> tuple[int, int, int, int]:
        return self.data.shape

    @property
    def occupancy(self) -> np.ndarray:
        """(D, H, W) bool: cells holding hair, ``|v|^2 >= 0.5`` (paper §4.3)."""
        occ = self._cache.get("occupancy")
        if occ is None:
            occ = np.einsum("cdhw,cdhw->dhw", self.data, self.data) >= OCCUPIED
            occ.flags.writeable = False
            self._cache["occupancy"] = occ
        return occ

    def sample(self, points: np.ndarray) -> np.ndarray:
        """Trilinear samples (..., 3) float32 at world points (..., 3); zero outside the box."""
        sampler = self._cache.get("sampler")
        if sampler is None:
            sampler = self._cache["sampler"] = FieldSampler(self.data, self.box)
        return sampler(points)

    def equals(self, other: OrientationField) -> bool:
        """Bit-exact equality."""
        return self.box == other.box and np.array_equal(self.data, other.data)

    def __repr__(self) -> str:
        return f"OrientationField{self.data.shape}, {int(self.occupancy.sum())} occupied cells"

    # -- .npz ------------------------------------------------------------
    def save(self, path) -> None:
        """Write ``path`` as .npz (format tag, version, data), exactly as given."""
        atomic_write(
            path,
            lambda f: np.savez_compressed(
                f, format=np.array(FORMAT), version=np.array(VERSION), data=self.data
            ),
        )

    @classmethod
    def load(cls, path) -> OrientationField:
        """Read a field written by :meth:`save`; a bad file raises :class:`FieldFileError`."""
        from hairsketch.safe_npz import read_npz

        path = Path(path)
        try:
            arrays = read_npz(path, ("format", "version", "data"), FieldFileError, "hairsketch field")
        except FieldFileError as e:
            if "no array" in e.problem:
                raise FieldFileError(path, f"not a hairsketch field file, missing {e.problem}") from None
            raise
        if arrays["format"].shape != () or str(arrays["format"]) != FORMAT:
            raise FieldFileError(f"{path}: format is {arrays['format']!r}, expected {FORMAT!r}")
        version = arrays["version"]
        if version.shape != () or not np.issubdtype(version.dtype, np.integer):
            raise FieldFileError(f"{path}: version must be an integer, got {version!r}")
        if not 1 <= int(version) <= VERSION:
            raise FieldFileError(f"{path}: field version {int(version)} is not supported (1..{VERSION})")
        data = arrays["data"]
        if data.dtype != np.float32:
            raise FieldFileError(f"{path}: field data must be float32, got {data.dtype}")
        return cls._checked(data, path)

    # -- .mat (Hair-GAN / NeuralHDHair) -------------------------------------
    def to_mat(self, path) -> None:
        """Write ``path`` as a MATLAB .mat file with variable ``Ori`` (layout in the module doc)."""
        import scipy.io

        _, D, H, W = self.data.shape
        # Ori[h, w, c * D + k] = data[c, D - 1 - k, h, w]
        ori = self.data[:, ::-1].transpose(2, 3, 0, 1).reshape(H, W, 3 * D)
        atomic_write(
            path, lambda f: scipy.io.savemat(f, {"Ori": np.ascontiguousarray(ori)}, do_compression=True)
        )

    @classmethod
    def from_mat(cls, path) -> OrientationField:
        """Read a Hair-GAN / NeuralHDHair .mat field (variable ``Ori``, H x W x 3D)."""
        import scipy.io

        from hairsketch.limits import limit, not_a, over

        path = Path(path)
        if path.is_dir():
            raise FieldFileError(path, "is a folder, not a .mat field file")
        if not path.is_file():
            raise FieldFileError(path, "no such file")
        if path.stat().st_size > limit("file_bytes"):
            raise FieldFileError(path, over("file_bytes", path.stat().st_size, "the file has"))
        with open(path, "rb") as f:
            head = f.read(8)
        if not head.startswith(b"MATLAB"):  # MATLAB 5 and 7.3 files (Hair-GAN's) start with it
            raise FieldFileError(
                path, "not a readable MATLAB .mat file (" + not_a("MATLAB 5", head).split("(")[1]
            )
        shapes = {(H, W, 3 * D): (D, H, W) for D, H, W in (FULL.grid_shape, HALF.grid_shape)}
        try:  # the headers only, so a wrong shape is refused before anything inflates
            listing = {name: (tuple(shape), cls) for name, shape, cls in scipy.io.whosmat(str(path))}
        except Exception as exc:  # scipy raises many kinds for a bad file
            raise FieldFileError(f"{path}: not a readable MATLAB .mat file ({exc})") from None
        if "Ori" not in listing:
            raise FieldFileError(f"{path}: no variable 'Ori' (found {sorted(listing)})")
        if listing["Ori"][0] not in shapes:
            raise FieldFileError(
                f"{path}: Ori must be 128 x 128 x 288 (H x W x 3*96) or 64 x 64 x 144, got "
                f"{' x '.join(map(str, listing['Ori'][0]))}"
            )
        try:
            contents = scipy.io.loadmat(
                str(path), variable_names=["Ori"], verify_compressed_data_integrity=False
            )
        except Exception as exc:  # scipy raises many kinds for a bad file
            raise FieldFileError(f"{path}: not a readable MATLAB .mat file ({exc})") from None
        if "Ori" not in contents:
            raise FieldFileError(f"{path}: no variable 'Ori' (found {sorted(listing)})")
        ori = np.asarray(contents["Ori"])
        if ori.shape not in shapes:
            raise FieldFileError(
                f"{path}: Ori must be 128 x 128 x 288 (H x W x 3*96) or 64 x 64 x 144, got "
                f"{' x '.join(map(str, ori.shape))}"
            )
        if not (np.issubdtype(ori.dtype, np.floating) or np.issubdtype(ori.dtype, np.integer)):
            raise FieldFileError(f"{path}: Ori must be real numbers, got {ori.dtype}")
        D, H, W = shapes[ori.shape]
        data = ori.reshape(H, W, 3, D).transpose(2, 3, 0, 1)[:, ::-1]
        return cls._checked(data.astype(np.float32), path)

    @classmethod
    def _checked(cls, data: np.ndarray, path: Path) -> OrientationField:
        if data.ndim != 4 or data.shape[0] != 3:
            raise FieldFileError(f"{path}: field data must have shape (3, D, H, W), got {data.shape}")
        try:
            box_for_grid(data.shape[1:])
        except ValueError as exc:
            raise FieldFileError(f"{path}: {exc}") from None
        finite = np.isfinite(data)
        if not finite.all():
            nan = int(np.count_nonzero(np.isnan(data)))
            inf = int(np.count_nonzero(~finite)) - nan
            raise FieldFileError(f"{path}: field holds {nan} NaN and {inf} infinite values")
        return cls(data)
