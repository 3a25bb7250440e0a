"""What the figure scripts of dataset samples share (``import samples_args`` from a script in this
folder): their command line and the samples it names."""

from __future__ import annotations

import argparse

from hairsketch.core.frame import View
from hairsketch.dataset.reader import Dataset

__all__ = ["sample_parser", "samples"]


def sample_parser(doc: str, out: str) -> argparse.ArgumentParser:
    """``--data``, ``--split`` (default val), ``--index`` (repeatable), ``--size`` and ``-o``
    (default ``out``), described by the first line of ``doc``."""
    parser = argparse.ArgumentParser(description=doc.splitlines()[0])
    parser.add_argument("--data", default="/work/data/v2")
    parser.add_argument("--split", default="val")
    parser.add_argument("--index", type=int, action="append", help="sample of --split (repeatable)")
    parser.add_argument("--size", type=int, default=256)
    parser.add_argument("-o", "--out", default=out)
    return parser


def samples(args, default: list[int]):
    """(dataset, index, sample, its record, its view) for each ``--index`` (``default`` without)."""
    ds = Dataset(args.data, args.split)
    for i in args.index or default:
        s = ds[i]
        yield ds, i, s, s["record"], View.from_dict(s["record"]["view"])
