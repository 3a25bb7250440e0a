"""A contact sheet of generated hairstyles, each seen from the front and the side, on the bust.

``python -m hairsketch.strands.styles.sheet [out.png]`` rewrites
``docs/images/styles.png`` (fixed seeds, so the sheet is reproducible).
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
        "bob",
        "long_wavy",
        "long_curly",
        "afro",
        "bangs",
        "side_swept",
        "ponytail",
        "bun",
        "undercut",
        "mohawk",
        "pixie",
    )
)


def contact_sheet(
    path: str | Path | None = None,
    styles: Sequence[tuple[str, int]] = SHEET_STYLES,
    n_strands: int = 10000,
    n_vertices: int = 100,
    size: int = 256,
    columns: int = 4,
    bust=None,
) -> np.ndarray:
    """Render ``styles`` (family, seed) in a front and a side view (yaw 90) each, tiled in a grid.

    path : where to write the PNG, or None
    returns : (H, W, 3) uint8 image; each cell is two ``size`` square views with a caption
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
        views = [render(strands, bust, v, config) for v in (View(), View(yaw=90.0))]
        cell = Image.fromarray(np.concatenate(views, axis=1))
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
    contact_sheet(out)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
