"""What several ``hairsketch`` commands share: view parsing, strand files, ``--fit``."""

from __future__ import annotations

import argparse


def _view(text: str):
    from hairsketch.core.frame import View

    try:
        return View.parse(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


#: Every strand file extension, for help texts (``hairsketch.strands.io.FORMATS``).
_HAIR_FORMATS = ".obj, .data (USC-HairSalon), .hair (cyHair), .abc (Alembic), .usd/.usda/.usdc"


def _load_hair(path: str, fit: bool = False):
    from hairsketch.cli.checks import warn_frame
    from hairsketch.strands.io import load_strands

    strands = load_strands(path)
    if fit:
        from hairsketch.strands.frame_check import fit_to_frame

        strands = fit_to_frame(strands)
    warn_frame(path, strands, fitted=fit)
    return strands


def _add_fit(p) -> None:
    p.add_argument(
        "--fit", action="store_true", help="align the strands to the bust by bounding box (another frame)"
    )
