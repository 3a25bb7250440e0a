"""``hairsketch data build``: hairstyles x views -> compressed shards plus a manifest.

Layout of a dataset folder::

    manifest.json           the build config, the splits and every sample's record
    shard_00000.npz         arrays of a few styles' samples, stacked (see samples.ARRAY_KEYS)
    shard_00000.json        the records of that shard; written last, so it marks the shard done

Two dataset versions (``BuildConfig.version``): **2**, the default, draws the
families by the weights of ``families_v2.V2_MIX`` (long, draped and layered
hair about half), views all round the head (``SampleConfig.yaw_weights``) and
hand-drawn-like sketches beside traced ones; **1** is the paper's settings of
the first build (every v1 family in turn, yaw +-30, traced sketches), which
``BuildConfig.preset(1)`` and ``hairsketch data build --version 1`` rebuild
bit for bit. Manifests written before versions existed read as version 1.

A build resumes: shards whose record file exists are skipped. Each file is
written to a temporary name and renamed, so stopping at any time leaves
only whole shards behind.
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from hairsketch.core.frame import box_for
from hairsketch.dataset.samples import SampleConfig, make_samples, random_views
from hairsketch.fileio import atomic_write

__all__ = ["BuildConfig", "DatasetError", "plan_styles", "build_dataset", "load_manifest", "split_of"]

FORMAT = "hairsketch.dataset"
VERSION = 1


class DatasetError(ValueError):
    """A dataset folder or build request that cannot be used."""


@dataclass(frozen=True)
class BuildConfig:
    """A dataset build. The same config always builds the same samples."""

    version: int = 2
    """Dataset version: 2 (the v2 family mix; set ``sample`` for its views and sketches) or 1."""
    styles: int = 660
    """Number of hairstyles (the paper's database has 653)."""
    scale: str = "half"
    """Field resolution: 'full' (128 x 128 x 96) or 'half' (64 x 64 x 48)."""
    seed: int = 0
    """Base seed of styles, views and sketches."""
    n_strands: int = 10000
    """Strands per procedural style."""
    n_vertices: int = 100
    """Most vertices per strand."""
    styles_per_shard: int = 4
    """Styles stored together in one shard."""
    from_data: str | None = None
    """A folder of USC-HairSalon .data files to use instead of procedural styles."""
    sample: SampleConfig = field(default_factory=SampleConfig)
    """Views and sketches per style."""

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def preset(cls, version: int = 2, **kw) -> BuildConfig:
        """The default build of dataset ``version`` (1 or 2), with ``kw`` overriding fields;
        a ``sample`` given as a dict overrides the preset's sample fields."""
        if version not in (1, 2):
            raise DatasetError(f"unknown dataset version {version!r}; choose 1 or 2")
        sample = kw.pop("sample", {})
        if isinstance(sample, dict):
            sample = SampleConfig.v1(**sample) if version == 1 else SampleConfig(**sample)
        return cls(version=version, sample=sample, **kw)

    @classmethod
    def from_dict(cls, d: dict) -> BuildConfig:
        """The config as stored in a manifest; keys a v1 manifest lacks take their v1 values."""
        d = dict(d)
        s = dict(d.pop("sample", {}))
        version = d.pop("version", 1)
        for key in ("strokes", "yaw_weights"):
            if s.get(key) is not None:
                s[key] = tuple(s[key])
        sample = SampleConfig.v1(**s) if version == 1 else SampleConfig(**s)
        return cls(version=version, **d, sample=sample)


def split_of(rank_in_family: int, family_index: int = 0) -> str:
    """The fixed split of the ``k``-th style of a family: 10% test, 5% validation.

    Shifting by the family index spreads the test styles over every family
    without making the same ranks the test ranks everywhere.
    """
    r = (rank_in_family + family_index) % 20
    if r in (9, 19):
        return "test"
    if r == 4:
        return "val"
    return "train"


def plan_styles(config: BuildConfig) -> list[dict]:
    """One record per style: index, family, seed (or source file), split."""
    if config.from_data:
        files = sorted(Path(config.from_data).glob("*.data"))
        if not files:
            raise DatasetError(f"{config.from_data}: no .data files found")
        files = files[: config.styles] if config.styles else files
        return [
            {"style": i, "family": "usc", "source": str(f), "seed": i, "split": split_of(i)}
            for i, f in enumerate(files)
        ]
    from hairsketch.strands.styles.families_v2 import family_mix

    names = family_mix(config.version)
    index = {f: k for k, f in enumerate(sorted(set(names)))}
    plan, rank = [], {}
    for i in range(config.styles):
        seed = int(np.random.SeedSequence([config.seed, i]).generate_state(1)[0])
        family = names[i % len(names)]
        k = rank.get(family, 0)
        rank[family] = k + 1
        plan.append({"style": i, "family": family, "seed": seed, "split": split_of(k, index[family])})
    return plan


def _shard_jobs(config: BuildConfig, plan: list[dict]) -> list[tuple[int, list[dict]]]:
    k = config.styles_per_shard
    return [(j, plan[i : i + k]) for j, i in enumerate(range(0, len(plan), k))]


def _shard_paths(out: Path, j: int) -> tuple[Path, Path]:
    return out / f"shard_{j:05d}.npz", out / f"shard_{j:05d}.json"


def _style_strands(rec: dict, config: BuildConfig, bust):
    if rec["family"] == "usc":
        from hairsketch.strands.io import read_data

        return read_data(rec["source"], min_vertices=2), {}
    from hairsketch.strands.styles import generate_style

    return generate_style(rec["family"], rec["seed"], config.n_strands, config.n_vertices, bust)


def build_shard(out: Path, j: int, styles: list[dict], config: BuildConfig) -> int:
    """Build one shard's samples and write its two files atomically; returns the sample count."""
    from hairsketch.core.bust import Bust

    bust = Bust.default()
    box = box_for(config.scale)
    arrays: dict[str, list[np.ndarray]] = {}
    records = []
    for rec in styles:
        strands, params = _style_strands(rec, config, bust)
        rng = np.random.default_rng(np.random.SeedSequence([config.seed, rec["style"], 1]))
        views = random_views(rng, config.sample)
        a, meta = make_samples(strands, bust, views, box, rng, config.sample)
        for key, v in a.items():
            arrays.setdefault(key, []).append(v)
        lengths = strands.lengths
        for k, m in enumerate(meta):
            records.append(
                {
                    **{key: rec[key] for key in ("style", "family", "seed", "split")},
                    "view_index": k,
                    **m,
                    "shard": j,
                    "offset": len(records),
                    "strands": len(strands),
                    "length_mean": float(lengths.mean()) if len(strands) else 0.0,
                    "length_max": float(lengths.max()) if len(strands) else 0.0,
                    "params": params,
                }
            )
    return write_shard(out, j, arrays, records)


def write_shard(out: Path, j: int, arrays: dict[str, list[np.ndarray]], records: list[dict]) -> int:
    """Write shard ``j``: the arrays (per key, a list of stacks to concatenate) and then
    its records, each atomically (the records mark the shard done); returns the count."""
    npz, rec_path = _shard_paths(out, j)
    stacked = {k: np.concatenate(v) for k, v in arrays.items()}
    atomic_write(npz, lambda f: np.savez_compressed(f, **stacked))
    atomic_write(rec_path, lambda f: f.write(json.dumps(records).encode()))
    return len(records)


def _worker(job):
    out, j, styles, config_dict = job
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    t0 = time.perf_counter()
    n = build_shard(Path(out), j, styles, BuildConfig.from_dict(config_dict))
    return j, n, len(styles), time.perf_counter() - t0


def build_dataset(
    out: str | os.PathLike, config: BuildConfig, workers: int = 2, progress: bool = True
) -> dict:
    """Build (or resume) a dataset in ``out``; returns the manifest."""
    from hairsketch.progress import Progress

    out = Path(out)
    box_for(config.scale)  # validates the scale
    out.mkdir(parents=True, exist_ok=True)
    _check_same_config(out, config)
    plan = plan_styles(config)
    _write_json(out / "manifest.json", _manifest(config, plan, []))  # marks the folder's config
    jobs = _shard_jobs(config, plan)
    todo = [(j, s) for j, s in jobs if not _shard_paths(out, j)[1].exists()]
    done_styles = len(plan) - sum(len(s) for _, s in todo)
    cfg = config.to_dict()
    bar = Progress(len(plan), "styles", "building", enabled=progress)
    with bar:
        bar.update(done_styles, note=f"resumed {done_styles}" if done_styles else "")
        run_shards(_worker, [(str(out), j, s, cfg) for j, s in todo], workers, bar, "samples")
    return finalize(out)


def run_shards(worker, jobs: list, workers: int, bar, unit: str) -> None:
    """Run ``worker(job) -> (shard, items, styles, seconds)`` for each job, in this
    process or in a pool of ``workers`` forked processes, advancing ``bar`` by styles."""
    if workers <= 1 or len(jobs) <= 1:
        results = map(worker, jobs)
        for j, n, k, dt in results:
            bar.update(k, note=f"shard {j}: {n} {unit} in {dt:.1f} s")
        return
    import multiprocessing as mp

    with mp.get_context("fork").Pool(workers) as pool:
        try:
            for j, n, k, dt in pool.imap_unordered(worker, jobs):
                bar.update(k, note=f"shard {j}: {n} {unit} in {dt:.1f} s")
        except KeyboardInterrupt:
            pool.terminate()
            raise


def _check_same_config(out: Path, config: BuildConfig) -> None:
    path = out / "manifest.json"
    if not path.exists():
        return
    old = json.loads(json.dumps(BuildConfig.from_dict(load_manifest(out, rebuild=False)["config"]).to_dict()))
    new = json.loads(json.dumps(config.to_dict()))  # as stored: tuples become lists
    if old != new:
        diff = sorted(k for k in set(old) | set(new) if old.get(k) != new.get(k))
        raise DatasetError(
            f"{out}: holds a dataset built with other settings ({', '.join(diff)}); "
            "use a new folder, or the same settings to resume"
        )


def _manifest(config: BuildConfig, plan: list[dict], samples: list[dict]) -> dict:
    from hairsketch import __version__

    try:
        from hairsketch.strands.styles import GENERATOR_VERSION
    except ImportError:  # pragma: no cover - older generators
        GENERATOR_VERSION = __version__
    splits = {s: sum(1 for p in plan if p["split"] == s) for s in ("train", "val", "test")}
    return {
        "format": FORMAT,
        "version": VERSION,
        "hairsketch": __version__,
        "generator_version": GENERATOR_VERSION,
        "dataset_version": config.version,
        "config": config.to_dict(),
        "styles": plan,
        "style_splits": splits,
        "complete": bool(samples) and len({s["style"] for s in samples}) == len(plan),
        "samples": samples,
    }


def finalize(out: Path) -> dict:
    """Collect every finished shard's records into manifest.json."""
    m = load_manifest(out, rebuild=False)
    config = BuildConfig.from_dict(m["config"])
    samples = []
    for j, _ in _shard_jobs(config, m["styles"]):
        rec = _shard_paths(out, j)[1]
        if rec.exists():
            samples.extend(json.loads(rec.read_text()))
    for i, s in enumerate(samples):
        s["index"] = i
    manifest = _manifest(config, m["styles"], samples)
    _write_json(out / "manifest.json", manifest)
    return manifest


def _write_json(path: Path, obj) -> None:
    atomic_write(path, lambda f: f.write(json.dumps(obj, indent=1).encode()))


def load_manifest(out: str | os.PathLike, rebuild: bool = True) -> dict:
    """The manifest of a dataset folder; with ``rebuild``, refreshed from the shard records."""
    out = Path(out)
    path = out / "manifest.json"
    if not path.exists():
        raise DatasetError(f"{out}: not a hairsketch dataset (no manifest.json)")
    try:
        m = json.loads(path.read_text())
    except (OSError, ValueError) as e:
        raise DatasetError(f"{path}: unreadable manifest ({e})") from None
    if not isinstance(m, dict) or m.get("format") != FORMAT:
        raise DatasetError(f"{path}: not a hairsketch dataset manifest")
    if m.get("version", 0) > VERSION:
        raise DatasetError(f"{path}: written by a newer hairsketch (version {m.get('version')})")
    if rebuild and not m.get("complete") and m.get("kind", "views") == "views":
        return finalize(out)
    return m
