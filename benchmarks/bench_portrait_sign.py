"""The sign rule on hair pulled up, and what a few strokes fix: a table for docs/PORTRAIT.md.

    .venv/bin/python benchmarks/bench_portrait_sign.py [--families bun ponytail mohawk long_straight bob]
        [--strokes 0 3 6 12] [--strands 3000]

For each held-out style (seed ``HELD_OUT_SEED``) a synthetic portrait
(:mod:`hairsketch.tools.portrait.synthetic`) goes through ``portrait_maps``;
its root-to-tip map is scored against the true map over the pixels both masks
share (:func:`~hairsketch.eval.portrait.map_errors`: the share of
pixels whose sign agrees, the directed error). Then ``k`` strokes stand for
the user's: traced on the *true* map inside the automatic mask
(:func:`hairsketch.core.trace.trace_sketch`, as the dataset's traced
sketches), they sign the photo's map near them
(:func:`~hairsketch.tools.portrait.orientation.sign_from_strokes`, what an
Update in a view with a photo does). Only the sign changes: the undirected
error is the photo's.
"""

from __future__ import annotations

import argparse


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    families = ["bun", "ponytail", "mohawk", "long_straight", "bob"]
    parser.add_argument("--families", nargs="+", default=families)
    parser.add_argument("--strokes", nargs="+", type=int, default=[0, 3, 6, 12])
    parser.add_argument("--strands", type=int, default=3000)
    args = parser.parse_args()
    from hairsketch.core.sketch import draw_strokes
    from hairsketch.core.trace import TraceConfig, trace_sketch
    from hairsketch.eval.portrait import map_errors
    from hairsketch.strands.styles.held_out import HELD_OUT_SEED
    from hairsketch.tools.portrait.build import portrait_maps
    from hairsketch.tools.portrait.orientation import sign_from_strokes
    from hairsketch.tools.portrait.synthetic import synthetic_portrait

    head = "".join(f"  {k:>2} strokes" for k in args.strokes)
    print(f"sign agreement (directed error) over the shared mask\n{'style':<16}{'undirected':>11}{head}")
    for family in args.families:
        p = synthetic_portrait(family, HELD_OUT_SEED, args.strands)
        maps = portrait_maps(p["photo"])
        cells = []
        und = None
        for k in args.strokes:
            ori = maps.orientation
            if k:
                strokes = trace_sketch(p["orientation"], p["mask"] & maps.mask, 0, TraceConfig(n_strokes=k))
                ori = sign_from_strokes(ori, draw_strokes(strokes[:k], maps.mask.shape), maps.mask)
            e = map_errors(maps.mask, ori, p["mask"], p["orientation"])
            und = e["undirected"]
            cells.append(f"{100 * e['sign_agree']:5.1f} % ({e['directed']:5.1f})")
        print(f"{family:<16}{und:>10.1f}°" + "".join(f"  {c}" for c in cells))


if __name__ == "__main__":
    main()
