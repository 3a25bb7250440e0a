"""What a dataset v2 sample costs against a v1 sample: time per style and bytes per sample.

    PYTHONPATH=. .venv/bin/python benchmarks/bench_dataset.py [--styles 6]

Grows ``--styles`` styles spread evenly over one round of each version's family
mix (10,000 strands x 100 vertices, as a build does), makes their 4 views with each version's sample
settings, and writes them as one compressed shard, in one process. Prints a
Markdown table: seconds per style (growing, then the 4 views) and compressed
bytes per sample. A full build of N styles on 2 cores takes about
N x (grow + views) / 2.
"""

from __future__ import annotations

import argparse
import io
import time

import numpy as np


def measure(version: int, styles: int) -> dict:
    from hairsketch.core.bust import Bust
    from hairsketch.core.frame import box_for
    from hairsketch.dataset.build import BuildConfig, _style_strands, plan_styles
    from hairsketch.dataset.samples import make_samples, random_views
    from hairsketch.strands.styles.families_v2 import family_mix

    round_ = len(family_mix(version))
    config = BuildConfig.preset(version, styles=round_)
    bust = Bust.default()
    box = box_for(config.scale)
    grow = views = 0.0
    arrays: dict[str, list] = {}
    n = 0
    plan = plan_styles(config)
    for rec in [plan[i] for i in np.linspace(0, round_, styles, endpoint=False).astype(int)]:
        t0 = time.perf_counter()
        strands, _ = _style_strands(rec, config, bust)
        t1 = time.perf_counter()
        rng = np.random.default_rng(np.random.SeedSequence([config.seed, rec["style"], 1]))
        a, meta = make_samples(strands, bust, random_views(rng, config.sample), box, rng, config.sample)
        t2 = time.perf_counter()
        grow, views = grow + t1 - t0, views + t2 - t1
        for k, v in a.items():
            arrays.setdefault(k, []).append(v)
        n += len(meta)
    buf = io.BytesIO()
    np.savez_compressed(buf, **{k: np.concatenate(v) for k, v in arrays.items()})
    return {"grow": grow / styles, "views": views / styles, "bytes": buf.tell() / n}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--styles", type=int, default=6)
    args = p.parse_args()
    from hairsketch.core.bust import Bust

    Bust.default().scalp_roots(14000, 0)  # warm the caches outside the timing
    print("| dataset | grow s / style | 4 views s / style | total s / style | KB / sample |")
    print("|---|---|---|---|---|")
    for version in (1, 2):
        r = measure(version, args.styles)
        print(
            f"| v{version} | {r['grow']:.2f} | {r['views']:.2f} | {r['grow'] + r['views']:.2f} "
            f"| {r['bytes'] / 1e3:.0f} |"
        )


if __name__ == "__main__":
    main()
