"""A dataset split held in memory as compact arrays, and random augmented batches of it."""

from __future__ import annotations

import os
from collections.abc import Sequence

import numpy as np

from hairsketch.dataset.build import DatasetError
from hairsketch.dataset.reader import V1_FALLBACK, Dataset
from hairsketch.progress import Progress

__all__ = ["load_split", "batch", "flip_x"]

#: keys whose first channel is an x component (negated by a left-right flip)
_VECTOR_KEYS = ("orientation", "sketch", "sketch_random", "sketch_traced", "field", "rotated")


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
