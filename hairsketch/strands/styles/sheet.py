"""A contact sheet of generated hairstyles, each seen from the front, the side and the back, on the bust.

``python -m hairsketch.strands.styles.sheet [out.png [family ...]]`` rewrites
``docs/images/styles.png`` (fixed seeds, so the sheet is reproducible); with
families named, it draws only those (seeds 0 and 1).
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from hairsketch.core.frame import View
from hairsketch.strands.styles import FAMILIES, generate_style

__all__ = ["SHEET_STYLES", "contact_sheet"]

#: The (family, seed) pairs of the documentation sheet: every family, the varied ones twice.
SHEET_STYLES: tuple[tuple[str, int], ...] = tuple((f, 0) for f in FAMILIES) + tuple(
    (f, 1)
    for f in (
        "long_draped",
        "front_draped",
        "layered",
        "tucked",
        "windswept",
        "spiral_curls",
        "loose_waves",
        "bob",
        "long_curly",
        "afro",
        "side_swept",
        "ponytail",
    )
)
#: Front, side (the bust's left, yaw 90) and back.
SHEET_VIEWS = (View(), View(yaw=90.0), View(yaw=180.0))


def contact_sheet(
    path: str | Path | None = None,
    styles: Sequence[tuple[str, int]] = SHEET_STYLES,
    n_strands: int = 10000,
    n_vertices: int = 100,
    size: int = 256,
    columns: int = 3,
    bust=None,
    views=SHEET_VIEWS,
) -> np.ndarray:
    """Render ``styles`` (family, seed) in ``views`` (front, side, back), tiled in a grid.

    path : where to write the PNG, or None
    returns : (H, W, 3) uint8 image; each cell is one ``size`` square per view with a caption
    """
    from PIL import Image, ImageDraw

    from hairsketch.core.images import save_png
    from hairsketch.core.render import RenderConfig, render

    if not styles:
        raise ValueError("a contact sheet needs at least one style")
    if bust is None:
        from hairsketch.core.bust import Bust

        bust = Bust.default()
    config = RenderConfig(size=size)
    cells = []
    for family, seed in styles:
        strands, params = generate_style(family, seed, n_strands=n_strands, n_vertices=n_vertices, bust=bust)
        pics = [render(strands, bust, v, config) for v in views]
        cell = Image.fromarray(np.concatenate(pics, axis=1))
        draw = ImageDraw.Draw(cell)
        draw.text((6, 5), f"{family} #{seed}  ({params['color'].replace('_', ' ')})", fill=(235, 235, 235))
        cells.append(np.asarray(cell))
    rows = -(-len(cells) // columns)
    h, w = cells[0].shape[:2]
    gap = 4
    sheet = np.full((rows * (h + gap) - gap, columns * (w + gap) - gap, 3), 18, np.uint8)
    for i, cell in enumerate(cells):
        r, c = divmod(i, columns)
        sheet[r * (h + gap) : r * (h + gap) + h, c * (w + gap) : c * (w + gap) + w] = cell
    if path is not None:
        save_png(path, sheet)
    return sheet


def main(argv: Sequence[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    out = Path(args[0]) if args else Path(__file__).resolve().parents[3] / "docs" / "images" / "styles.png"
    fams = [a for a in args[1:]]
    if fams:  # a sheet of some families only (seeds 0 and 1), for a closer look
        contact_sheet(out, tuple((f, s) for f in fams for s in (0, 1)))
    else:
        contact_sheet(out)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
