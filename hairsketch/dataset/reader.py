"""Reading a built dataset: samples by index, split listings, statistics and pictures."""

from __future__ import annotations

import os
from collections import Counter
from functools import lru_cache
from pathlib import Path

import numpy as np

from hairsketch.dataset.build import DatasetError, load_manifest

__all__ = ["Dataset", "dataset_stats", "format_stats", "sample_picture", "V1_FALLBACK"]

#: Arrays of v2 samples that a v1 sample stands in for with another of its arrays.
V1_FALLBACK = {"sketch_mask": "mask", "sketch_traced": "sketch"}


class Dataset:
    """Random access to the samples of a dataset folder.

    ``ds[i]`` is a dict of float32 / bool arrays (see ``samples.ARRAY_KEYS`` and
    ``samples.V2_KEYS``) plus ``"record"``, the sample's manifest entry. Samples of
    a v1 dataset get the v2 arrays from :data:`V1_FALLBACK` (their sketch is traced,
    its mask the true one) and ``sketch_kind`` ``"traced"``.
    """

    def __init__(self, root: str | os.PathLike, split: str | None = None):
        self.root = Path(root)
        self.manifest = load_manifest(self.root)
        samples = self.manifest["samples"]
        if split is not None:
            if split not in ("train", "val", "test"):
                raise DatasetError(f"split must be train, val or test, got {split!r}")
            samples = [s for s in samples if s["split"] == split]
        for r in samples:
            r.setdefault("sketch_kind", "traced")
        self.records = samples
        self._load = lru_cache(maxsize=4)(self._load_shard)

    def __len__(self) -> int:
        return len(self.records)

    def _load_shard(self, j: int) -> dict[str, np.ndarray]:
        path = self.root / f"shard_{j:05d}.npz"
        try:
            with np.load(path) as z:
                return {k: z[k] for k in z.files}
        except (OSError, ValueError) as e:
            raise DatasetError(f"{path}: cannot read shard ({e})") from None

    def __getitem__(self, i: int) -> dict:
        if not -len(self) <= i < len(self):
            raise IndexError(f"sample {i} out of range (0..{len(self) - 1})")
        rec = self.records[i]
        shard = self._load(rec["shard"])
        k = rec["offset"]
        out = {key: (v[k] if v.dtype == np.bool_ else v[k].astype(np.float32)) for key, v in shard.items()}
        for key, stand_in in V1_FALLBACK.items():
            if key not in out and stand_in in out:
                out[key] = out[stand_in]
        out["record"] = rec
        return out


def dataset_stats(root: str | os.PathLike, bins: int = 10) -> dict:
    """Counts per family and split, and histograms of strand length and field occupancy."""
    ds = Dataset(root)
    per = Counter((r["family"], r["split"]) for r in ds.records)
    kinds = Counter(r.get("sketch_kind", "traced") for r in ds.records)
    from hairsketch.dataset.samples import yaw_bucket

    buckets = Counter(yaw_bucket(r["view"]["yaw"]) for r in ds.records)
    families = sorted({r["family"] for r in ds.records})
    lengths = np.array([r["length_mean"] for r in ds.records if r["view_index"] == 0])
    occupancy = []
    for j in sorted({r["shard"] for r in ds.records}):
        f = ds._load(j)["field"].astype(np.float32)
        occupancy.extend(((f**2).sum(axis=1) >= 0.5).mean(axis=(1, 2, 3)).tolist())
    occupancy = np.asarray(occupancy)
    size = sum(p.stat().st_size for p in ds.root.glob("shard_*"))
    return {
        "root": str(ds.root),
        "samples": len(ds),
        "styles": len({r["style"] for r in ds.records}),
        "complete": ds.manifest["complete"],
        "bytes": size,
        "families": {f: {s: per[(f, s)] for s in ("train", "val", "test")} for f in families},
        "sketch_kinds": dict(sorted(kinds.items())),
        "yaw_buckets": {b: buckets.get(b, 0) for b in ("front", "side", "back")},
        "dataset_version": ds.manifest.get("dataset_version", 1),
        "length_hist": np.histogram(lengths, bins=bins) if lengths.size else None,
        "occupancy_hist": np.histogram(occupancy, bins=bins) if occupancy.size else None,
    }


def format_stats(st: dict) -> str:
    lines = [
        f"{st['root']}: {st['samples']} samples of {st['styles']} styles, "
        f"{st['bytes'] / 1e6:.1f} MB{'' if st['complete'] else ' (incomplete build)'}",
        "",
        f"{'family':<20}{'train':>7}{'val':>6}{'test':>6}",
    ]
    for f, c in st["families"].items():
        lines.append(f"{f:<20}{c['train']:>7}{c['val']:>6}{c['test']:>6}")
    lines += [
        "",
        f"dataset version {st['dataset_version']}; sketch kinds: "
        + ", ".join(f"{k} {v}" for k, v in st["sketch_kinds"].items()),
        "views by yaw: " + ", ".join(f"{k} {v}" for k, v in st["yaw_buckets"].items()),
    ]
    for name, key, fmt in (
        ("mean strand length per style (units)", "length_hist", "{:.3f}"),
        ("field occupancy per sample (fraction of cells)", "occupancy_hist", "{:.4f}"),
    ):
        if st[key] is None:
            continue
        counts, edges = st[key]
        lines += ["", name]
        top = max(counts.max(), 1)
        for c, a, b in zip(counts, edges[:-1], edges[1:], strict=True):
            bar = "#" * int(round(30 * c / top))
            lines.append(f"  {fmt.format(a)} - {fmt.format(b)}  {c:>5}  {bar}")
    return "\n".join(lines)


def sample_picture(sample: dict, scale: int = 3) -> np.ndarray:
    """Orientation, mask, depth, traced and random sketches, and the field's projection."""
    from hairsketch.core.images import depth_to_rgb, mask_to_rgb, orientation_to_rgb, side_by_side

    field = sample["field"]
    occ = (field**2).sum(axis=0) >= 0.5  # (D, H, W)
    # the front-most occupied cell of each column, seen from the camera (+z, high d)
    d = field.shape[1]
    front = np.where(occ.any(axis=0), d - 1 - np.argmax(occ[::-1], axis=0), -1)
    h, w = np.indices(front.shape)
    proj = np.where(front >= 0, field[:2, np.clip(front, 0, d - 1), h, w], 0.0)
    rep = sample["mask"].shape[0] // proj.shape[1]
    proj = np.kron(proj, np.ones((1, rep, rep), np.float32))
    pics = [
        orientation_to_rgb(sample["orientation"], sample["mask"]),
        mask_to_rgb(sample["mask"]),
        depth_to_rgb(sample["depth"]),
        orientation_to_rgb(sample["sketch"]),
        orientation_to_rgb(sample["sketch_random"]),
        orientation_to_rgb(proj),
    ]
    rec = sample["record"]
    labels = [
        f"{rec['family']} #{rec['style']} ({rec['split']})",
        "mask",
        "bust depth",
        f"{rec.get('sketch_kind', 'traced')} sketch ({rec['strokes']})",
        "random selection",
        "field, front cells (x, y)",
    ]
    return side_by_side(pics, labels, scale=scale)
