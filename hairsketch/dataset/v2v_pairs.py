"""``hairsketch data build-v2v``: V2VNet training pairs (paper section 4.2).

For each style of a built dataset (:mod:`.build`):

1. run the trained O2VNet on the style's front-view maps to get Y;
2. grow strands from Y;
3. for each of a few random new views, rotate those strands and voxelize
   them again to get R(Y) (the grid itself is never rotated: that aliases);
4. crop random bites out of R(Y)'s silhouette as seen from the new view
   (:func:`crop_columns`), so that it differs from the new mask;
5. pair R(Y) with the style's ground-truth maps and field in that view,
   made from the regenerated ground-truth strands.

New views turn much further than the dataset's (yaw up to 135 degrees
either way by default): a multi-view edit is made from the side or the back.

The folder has the dataset layout (``manifest.json`` plus shards, readable
with :class:`hairsketch.dataset.reader.Dataset`), ``"kind": "v2v"`` in the
manifest, and one more array per sample, ``"rotated"`` (R(Y), float16).
A build resumes: finished shards are skipped.
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from hairsketch.core.frame import View, box_for
from hairsketch.dataset.build import (
    FORMAT,
    VERSION,
    DatasetError,
    _shard_paths,
    _write_json,
    load_manifest,
    run_shards,
    write_shard,
)
from hairsketch.dataset.samples import SampleConfig, make_samples

__all__ = ["V2VBuildConfig", "build_v2v_pairs", "crop_columns", "new_views", "style_pairs"]

KIND = "v2v"


@dataclass(frozen=True)
class V2VBuildConfig:
    """A V2VNet pair build; the same config and source always build the same pairs."""

    source: str = "data/half"
    """The dataset folder whose styles, front views and splits are used."""
    o2v: str = "o2v"
    """The O2VNet weights that make Y (a shipped name or a path)."""
    pairs_per_style: int = 10
    """New views per training style (the paper has 5,000 pairs: 528 styles x 10)."""
    eval_pairs_per_style: int = 2
    """New views per validation and test style."""
    train_styles: int | None = None
    """Use only the first N training styles (None: all)."""
    eval_styles: int | None = None
    """Use only the first N validation and the first N test styles (None: all)."""
    yaw: float = 135.0
    """New views: yaw uniform in +- this, degrees."""
    pitch: float = 15.0
    roll: float = 10.0
    crop_probability: float = 0.75
    """Chance that a pair's R(Y) gets bites cropped out of its silhouette."""
    crop_radius: tuple[float, float] = (0.06, 0.2)
    """Bite radius range, as a fraction of the volume's width."""
    crop_max: int = 3
    """At most this many bites per pair."""
    crop_fraction: float = 0.4
    """A bite that would take the cut past this fraction of the silhouette is not taken."""
    growth_roots: int = 4000
    """Strands grown from Y (R(Y) is voxelized from them)."""
    seed: int = 0
    styles_per_shard: int = 4

    def to_dict(self) -> dict:
        return json.loads(json.dumps(asdict(self)))


def new_views(rng: np.random.Generator, n: int, config: V2VBuildConfig) -> list[View]:
    """``n`` random views, uniform in the configured ranges."""
    out = []
    for _ in range(n):
        y, p, r = rng.uniform(-1, 1, 3) * [config.yaw, config.pitch, config.roll]
        out.append(View(round(float(y), 3), round(float(p), 3), round(float(r), 3)))
    return out


def crop_columns(
    field: np.ndarray, rng: np.random.Generator, config: V2VBuildConfig
) -> tuple[np.ndarray, np.ndarray]:
    """Cut random discs out of a field's silhouette, through every depth.

    field : (3, D, H, W). Each disc is centred on a random silhouette-boundary
    column (an occupied column with an empty 4-neighbour), radius drawn from
    ``config.crop_radius`` times W; a bite that would cut more than
    ``config.crop_fraction`` of the silhouette's columns is redrawn smaller
    (halved radius, at most 4 times) or left out. Returns the cropped copy and the (H, W)
    bool mask of the columns cut (all False when the draw made no crop).
    """
    from hairsketch.core.metrics import occupied

    _, _, h, w = field.shape
    cols = occupied(field).any(0)
    cut = np.zeros((h, w), bool)
    if not cols.any() or rng.random() >= config.crop_probability:
        return field.copy(), cut
    padded = np.pad(cols, 1)
    inner = padded[:-2, 1:-1] & padded[2:, 1:-1] & padded[1:-1, :-2] & padded[1:-1, 2:]
    edge = np.argwhere(cols & ~inner)
    hh, ww = np.mgrid[0:h, 0:w]
    limit = config.crop_fraction * cols.sum()
    for _ in range(int(rng.integers(1, config.crop_max + 1))):
        ch, cw = edge[rng.integers(len(edge))]
        r = rng.uniform(*config.crop_radius) * w
        for _ in range(5):
            bite = cut | ((hh - ch) ** 2 + (ww - cw) ** 2 <= r * r)
            if (bite & cols).sum() <= limit:
                cut = bite
                break
            r /= 2
    out = field.copy()
    out[:, :, cut] = 0.0
    return out, cut


def style_pairs(
    front: dict, strands, bust, o2v, views: list[View], box, rng: np.random.Generator, config: V2VBuildConfig
) -> tuple[dict[str, np.ndarray], list[dict]]:
    """One style's pairs: arrays stacked on a leading pair axis, and per-pair metadata.

    front : the style's view-0 sample (``orientation`` (2, S, S), ``depth`` (S, S));
    strands : its ground-truth strands (world frame); o2v : an O2VNet generator.
    """
    from hairsketch.core.raster import voxelize
    from hairsketch.models.inference import orientation_to_field
    from hairsketch.strands.growth import GrowthConfig, grow_strands

    y = orientation_to_field(o2v, front["orientation"], front["depth"])
    grown = grow_strands(y, bust, GrowthConfig(n_roots=config.growth_roots, seed=int(rng.integers(2**31))))
    arrays, meta = make_samples(strands, bust, views, box, rng, SampleConfig())
    rotated, cut_cells = [], []
    for view in views:
        r, cut = crop_columns(voxelize(grown.rotated(view), box), rng, config)
        rotated.append(r)
        cut_cells.append(int(cut.sum()))
    arrays["rotated"] = np.stack(rotated).astype(np.float16)
    for m, c in zip(meta, cut_cells, strict=True):
        m["cut_columns"] = c
        m["grown"] = len(grown)
    return arrays, meta


def _plan(source: dict, config: V2VBuildConfig) -> list[dict]:
    """The styles to use, each with its front sample's index and pair count."""
    fronts = {s["style"]: s for s in source["samples"] if s["view_index"] == 0}
    plan, taken = [], {"train": 0, "val": 0, "test": 0}
    limits = {"train": config.train_styles, "val": config.eval_styles, "test": config.eval_styles}
    for style in source["styles"]:
        split, front = style["split"], fronts.get(style["style"])
        if front is None or (limits[split] is not None and taken[split] >= limits[split]):
            continue
        taken[split] += 1
        n = config.pairs_per_style if split == "train" else config.eval_pairs_per_style
        plan.append({**style, "front_index": front["index"], "pairs": n})
    return plan


def _build_shard(out: Path, j: int, styles: list[dict], config: V2VBuildConfig) -> int:
    import torch

    from hairsketch.core.bust import Bust
    from hairsketch.dataset.build import BuildConfig, _style_strands
    from hairsketch.dataset.reader import Dataset
    from hairsketch.models.inference import load_generator

    torch.set_num_threads(1)
    source = Dataset(config.source)
    src_config = BuildConfig.from_dict(source.manifest["config"])
    box = box_for(src_config.scale)
    bust, o2v = Bust.default(), load_generator(config.o2v, backend="torch")  # training data: torch
    arrays: dict[str, list[np.ndarray]] = {}
    records: list[dict] = []
    for rec in styles:
        rng = np.random.default_rng(np.random.SeedSequence([config.seed, rec["style"], 2]))
        strands, _ = _style_strands(rec, src_config, bust)
        views = new_views(rng, rec["pairs"], config)
        a, meta = style_pairs(source[rec["front_index"]], strands, bust, o2v, views, box, rng, config)
        for key, v in a.items():
            arrays.setdefault(key, []).append(v)
        for m in meta:
            records.append(
                {
                    **{k: rec[k] for k in ("style", "family", "seed", "split")},
                    **m,
                    "shard": j,
                    "offset": len(records),
                }
            )
    return write_shard(out, j, arrays, records)


def _worker(job):
    out, j, styles, config_dict = job
    t0 = time.perf_counter()
    cfg = dict(config_dict)
    cfg["crop_radius"] = tuple(cfg["crop_radius"])
    n = _build_shard(Path(out), j, styles, V2VBuildConfig(**cfg))
    return j, n, len(styles), time.perf_counter() - t0


def _manifest(config: V2VBuildConfig, plan: list[dict], samples: list[dict], source: dict) -> dict:
    from hairsketch import __version__

    splits = {s: sum(1 for p in plan if p["split"] == s) for s in ("train", "val", "test")}
    return {
        "format": FORMAT,
        "version": VERSION,
        "kind": KIND,
        "hairsketch": __version__,
        "generator_version": source.get("generator_version"),
        "config": config.to_dict(),
        "source_config": source["config"],
        "styles": plan,
        "style_splits": splits,
        "complete": bool(samples) and len({s["style"] for s in samples}) == len(plan),
        "samples": samples,
    }


def build_v2v_pairs(
    out: str | os.PathLike, config: V2VBuildConfig, workers: int = 2, progress: bool = True
) -> dict:
    """Build (or resume) V2VNet pairs in ``out``; returns the manifest."""
    from hairsketch.models.inference import weights_info
    from hairsketch.progress import Progress

    out = Path(out)
    source = load_manifest(config.source)
    if source.get("kind", "views") != "views":
        raise DatasetError(f"{config.source}: not a views dataset (it is {source.get('kind')!r})")
    weights_info(config.o2v)  # fails early, naming the weights file (no torch work before fork)
    old_path = out / "manifest.json"
    if old_path.exists():
        old = json.loads(old_path.read_text())
        if old.get("kind") != KIND or old.get("config") != config.to_dict():
            raise DatasetError(
                f"{out}: holds data built with other settings; "
                "use a new folder, or the same settings to resume"
            )
    out.mkdir(parents=True, exist_ok=True)
    plan = _plan(source, config)
    if not plan:
        raise DatasetError(f"{config.source}: no styles with a front view")
    _write_json(old_path, _manifest(config, plan, [], source))
    k = config.styles_per_shard
    jobs = [(j, plan[i : i + k]) for j, i in enumerate(range(0, len(plan), k))]
    todo = [(j, s) for j, s in jobs if not _shard_paths(out, j)[1].exists()]
    done = len(plan) - sum(len(s) for _, s in todo)
    cfg = config.to_dict()
    with Progress(len(plan), "styles", "building V2V pairs", enabled=progress) as bar:
        bar.update(done, note=f"resumed {done}" if done else "")
        run_shards(_worker, [(str(out), j, s, cfg) for j, s in todo], workers, bar, "pairs")
    samples = []
    for j, _ in jobs:
        samples.extend(json.loads(_shard_paths(out, j)[1].read_text()))
    for i, s in enumerate(samples):
        s["index"] = i
    manifest = _manifest(config, plan, samples, source)
    _write_json(old_path, manifest)
    return manifest
