"""The sketch panel's backdrop (bust and current hair in the sketch view) drawn by the GPU renderer.

A CPU render of 10k strands takes seconds to tens of seconds on a busy
laptop; the strand view's GL renderer draws the same picture in a fraction
of a second, on the UI thread where its context is current. The sketch view
is an orthographic camera looking down -z at the bust rotated by the
:class:`~hairsketch.core.frame.View` about the box centre, the image
spanning the box's x-y face exactly as the sketch's pixels do
(``Box.world_to_pixel``): :class:`SketchCamera` gives the renderer that view.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hairsketch.app.camera import orthographic
from hairsketch.core.frame import FULL, Box, View

__all__ = ["GLBackdrop", "SketchCamera"]


def _style():
    from hairsketch.app.strand_gl import StrandStyle

    return StrandStyle(bust_color=(0.42, 0.4, 0.39), background=(0.2, 0.22, 0.26), min_px_width=1.0)


@dataclass(frozen=True)
class SketchCamera:
    """The sketch ``view`` as a camera for :meth:`StrandRenderer.render` (orthographic, fov 0)."""

    view: View = View()
    box: Box = FULL
    fov: float = 0.0

    def view_matrix(self) -> np.ndarray:
        """(4, 4) float32 world-to-eye: the view's rotation about the box centre, then the
        eye on +z in front of the box, centred on its x-y face."""
        b = self.box
        c = np.asarray(b.center, np.float64)
        r = self.view.matrix
        eye = np.array([(b.lo[0] + b.hi[0]) / 2, (b.lo[1] + b.hi[1]) / 2, b.hi[2] + 1.0])
        m = np.eye(4)
        m[:3, :3] = r
        m[:3, 3] = c - r @ c - eye
        return m.astype(np.float32)

    def projection_matrix(self, aspect: float) -> np.ndarray:
        height = float(self.box.hi[1] - self.box.lo[1])
        return orthographic(height, aspect, 0.05, float(self.box.hi[2] - self.box.lo[2]) + 4.0)


class GLBackdrop:
    """A square renderer of the bust and hair in sketch views, on the app's GL context.

    size : picture side in pixels
    """

    def __init__(self, ctx, bust, size: int = 512):
        from hairsketch.app.strand_gl import StrandRenderer

        self.ctx, self.size = ctx, int(size)
        self.renderer = StrandRenderer(ctx, (self.size, self.size), samples=0, style=_style())
        self.renderer.set_bust(bust.vertices, bust.faces, bust.vertex_normals)
        self._strands = None
        self.lod = True
        """Draw every ``lod_step``-th strand, wider (a guide under the sketch: fast on software GL)."""

    def picture(self, view: View, strands=None, occlusion=None) -> np.ndarray:
        """(size, size, 3) uint8 sRGB: bust and ``strands`` seen in ``view`` (call on the UI thread)."""
        if strands is not self._strands:
            self.renderer.set_strands(strands, occlusion)
            self._strands = strands
        self.renderer.render(SketchCamera(view), antialias=False, lod=self.lod)
        img = self.renderer.read()
        if self.ctx.screen is not None:  # a window's context: dearpygui draws to it next
            self.ctx.screen.use()
        return img

    def release(self) -> None:
        self.renderer.release()
