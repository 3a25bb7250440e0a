"""docs/images/curves_s2o.png, curves_o2v.png and curves_v2v.png: training curves of the shipped runs.

    .venv/bin/python benchmarks/figure_curves.py --runs runs

Reads each run's history.json (written by `hairsketch train`): the training
loss, and the validation figures, per run, one line each.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from hairsketch.core.plot import line_plot

S2O = {
    "S2ONet": "s2oP-full",
    "S2ONet, random selection": "s2oP-random",
    "cpu (stop 12)": "s2o3-full",
    "cpu, random (stop 12)": "s2o3-random",
    "cpu, GAN from 2,500": "s2o-full-v2",
}
O2V = {
    "O2VNet": "o2vC-raw",
    "without proj. & Lap.": "o2vC-no_proj",
    "HairGAN-style 2D": "o2vC-2d",
    "O2VNet, half schedule (stop 12)": "o2vB-raw",
    "without proj., half schedule (stop 12)": "o2vB-no_proj",
    "2D raw proj., GAN from 680 (stop 10)": "o2v-2d-gan",
}

V2V = {"V2VNet": "v2v-no_proj", "Delanoy-style 2D update": "v2v-2d"}


def _series(runs: Path, table: dict, key: str, where: str = "val", upto: int | None = None):
    out = {}
    for label, run in table.items():
        f = runs / run / "history.json"
        if not f.is_file():
            continue
        rows = [r for r in json.loads(f.read_text())[where] if upto is None or r["step"] <= upto]
        out[label] = ([r["step"] for r in rows], [r[key] for r in rows])
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", default="runs")
    parser.add_argument("--out", default="docs/images")
    args = parser.parse_args()
    runs, out = Path(args.runs), Path(args.out)
    line_plot(
        [
            (
                "S2ONet: training loss (L2)",
                _series(runs, {k: v for k, v in S2O.items() if "GAN" not in k}, "loss_g", "log"),
            ),
            ("S2ONet: validation MSE", _series(runs, S2O, "mse")),
            ("S2ONet: validation angle (deg)", _series(runs, S2O, "angle")),
        ],
        out / "curves_s2o.png",
        size=(460, 280),
    )
    line_plot(
        [
            ("O2VNet: validation angle (deg)", _series(runs, O2V, "angle")),
            ("O2VNet: validation occupancy IoU", _series(runs, O2V, "iou")),
            ("O2VNet: validation MSE", _series(runs, O2V, "mse")),
        ],
        out / "curves_o2v.png",
        size=(460, 280),
    )
    line_plot(
        [
            ("V2VNet: training loss (L2 + 0.1 L_ori)", _series(runs, V2V, "loss_g", "log")),
            ("V2VNet: validation angle (deg)", _series(runs, V2V, "angle")),
            ("V2VNet: validation hidden-voxel error", _series(runs, V2V, "keep")),
        ],
        out / "curves_v2v.png",
        size=(460, 280),
    )
    print(f"wrote {out / 'curves_s2o.png'}, {out / 'curves_o2v.png'} and {out / 'curves_v2v.png'}")


if __name__ == "__main__":
    main()
