"""A dataset split held in memory as compact arrays, and random augmented batches of it."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from hairsketch.dataset.build import DatasetError
from hairsketch.dataset.reader import V1_FALLBACK, Dataset
from hairsketch.fileio import atomic_write
from hairsketch.progress import Progress

__all__ = ["DERIVED_KEYS", "load_split", "batch", "flip_x", "diffusion_cache"]

#: Keys a task derives from the stored arrays (``Task.prepare``), never read from a shard.
DERIVED_KEYS = ("diffusion",)

#: keys whose first channel is an x component (negated by a left-right flip)
_VECTOR_KEYS = ("orientation", "sketch", "sketch_random", "sketch_traced", "field", "rotated", "diffusion")


def load_split(
    root: str | os.PathLike, split: str, keys: Sequence[str], limit: int | None = None, quiet: bool = True
) -> dict[str, np.ndarray]:
    """Stack ``keys`` of every sample of ``split`` (at most ``limit``), in their
    on-disk dtypes (float16 / bool), plus ``"style"`` (int) and ``"family"`` (str)."""
    ds = Dataset(root, split)
    if len(ds) == 0:
        raise DatasetError(f"{root}: no {split!r} samples")
    records = ds.records[: limit if limit is not None else len(ds)]
    out: dict[str, list] = {k: [] for k in keys}
    with Progress(len(records), "samples", f"loading {split}", every=1.0, enabled=not quiet) as bar:
        for rec in records:
            shard = ds._load(rec["shard"])
            for k in keys:
                src = k if k in shard else V1_FALLBACK.get(k, k)  # a v1 shard stands in
                if src not in shard:
                    raise DatasetError(f"{root}: shard {rec['shard']} has no array {k!r}")
                out[k].append(shard[src][rec["offset"]])
            bar.update(1)
    arrays = {k: np.stack(v) for k, v in out.items()}
    arrays["style"] = np.array([r["style"] for r in records])
    arrays["family"] = np.array([r["family"] for r in records])
    arrays["sketch_kind"] = np.array([r.get("sketch_kind", "traced") for r in records])
    return arrays


def flip_x(key: str, a: np.ndarray) -> np.ndarray:
    """Mirror one sample's array left-right (the last axis is x); vectors get x negated."""
    a = a[..., ::-1]
    if key in _VECTOR_KEYS:
        a = a.copy()
        a[0] = -a[0]
    return np.ascontiguousarray(a)


def batch(
    arrays: dict[str, np.ndarray], index: np.ndarray, keys: Sequence[str], flips: np.ndarray | None = None
) -> dict[str, np.ndarray]:
    """float32 arrays ``(B, ...)`` of the samples ``index``; ``flips[i]`` mirrors sample i."""
    out = {}
    for k in keys:
        rows = []
        for j, i in enumerate(index):
            a = arrays[k][i]
            if flips is not None and flips[j]:
                a = flip_x(k, a)
            rows.append(a)
        out[k] = np.stack(rows).astype(np.float32)
    return out


def diffusion_cache(
    arrays: dict[str, np.ndarray], root: str | os.PathLike, split: str, sketch_key: str, mask_key: str
) -> np.ndarray:
    """The Laplacian diffusion (:func:`~hairsketch.models.laplace.diffuse_strokes`) of each
    sample's ``sketch_key`` over its ``mask_key``: (N, 2, S, S) float16.

    Computed once and kept as ``ROOT/derived/diffusion-SPLIT-SKETCH-MASK-N.npy`` (a cache: the
    same arrays give the same file; an unwritable dataset folder just recomputes). A cached
    file is used only if it was made from the same samples (their styles and views)."""
    from hairsketch.models.laplace import diffuse_strokes

    n = len(arrays[sketch_key])
    folder = Path(root) / "derived"
    path = folder / f"diffusion-{split}-{sketch_key}-{mask_key}-{n}.npy"
    stamp = np.asarray(arrays["style"], np.int64)
    if path.is_file():
        try:
            with np.load(path.with_suffix(".npz")) as z:
                same = np.array_equal(z["style"], stamp)
            if same:
                cached = np.load(path)
                if cached.shape == (n, *arrays[sketch_key].shape[1:]):
                    return cached
        except (OSError, ValueError, KeyError):
            pass
    out = np.empty((n, *arrays[sketch_key].shape[1:]), np.float16)
    with Progress(n, "samples", f"diffusing {split} strokes", every=1.0) as bar:
        for i in range(n):
            out[i] = diffuse_strokes(arrays[sketch_key][i].astype(np.float32), arrays[mask_key][i])
            bar.update(1)
    try:
        folder.mkdir(exist_ok=True)
        atomic_write(path, lambda f: np.save(f, out))
        atomic_write(path.with_suffix(".npz"), lambda f: np.savez(f, style=stamp))
    except (OSError, ValueError):  # an unwritable dataset folder
        pass
    return out
