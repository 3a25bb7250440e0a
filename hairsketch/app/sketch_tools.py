"""The sketch panel's tools as pure state machines: mask lasso (add, subtract), stroke, eraser.

No GUI here: a :class:`SketchTools` is fed ``press(x, y)``, ``drag(x, y)``
and ``release(x, y)`` in **panel pixels** (origin top left, y down, the
panel ``panel_size`` pixels square) and answers with the new
:class:`~hairsketch.core.sketch.Sketch` to record as a ``sketch`` session
operation (or None when the gesture changed nothing). The window draws
:attr:`SketchTools.sketch` plus :attr:`SketchTools.preview` (the gesture in
progress) and records what ``release`` returns; tests drive the same calls.

Conventions
-----------
* Sketches made here have ``image_size = (SKETCH_SIZE, SKETCH_SIZE)``; panel
  pixels scale to sketch pixels by ``SKETCH_SIZE / panel_size``.
* Mask add: the lasso's polygon joins the sketch's mask polygons (exact).
  Mask subtract: the mask becomes ``fill(mask) & ~fill(lasso)`` on a
  ``MASK_GRID``-pixel grid, stored as :func:`mask_to_polygons` rectangles
  scaled back to sketch pixels (so a subtract is exact to 1 / MASK_GRID of
  the image, 2 sketch pixels, half a network pixel).
* Strokes run root to tip in drawing order; samples closer than
  ``MIN_STEP`` sketch pixels to the previous kept one are dropped.
* A view with hair and no mask of its own starts from the hair's outline
  there (``show(..., outline=)``, :func:`~hairsketch.pipeline.hair_outline`):
  it is the mask shown and the one Mask + and Mask - edit, since an Update
  takes its view's mask as the hair's outline in full. So does a view whose
  mask was drawn before the hair changed in another view (``stale``): its
  strokes stay, its old mask is not shown.
* The eraser works on what its press touches: pressed within
  ``ERASER_RADIUS`` sketch pixels of a stroke, the gesture removes every
  stroke that near the cursor along the drag and leaves the mask alone
  (strokes lie on the mask); pressed elsewhere, it removes the mask polygons
  containing the cursor or with an edge that near. One operation per gesture.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hairsketch.core.frame import View
from hairsketch.core.sketch import Sketch, fill_polygons, mask_to_polygons

__all__ = [
    "ERASER_RADIUS",
    "MASK_GRID",
    "MIN_STEP",
    "SKETCH_SIZE",
    "TOOLS",
    "Gesture",
    "SketchTools",
    "arrowhead",
    "point_segment_distance",
    "points_in_polygon",
]

SKETCH_SIZE = 512
"""Side of the sketches the panel makes, in sketch pixels."""
MASK_GRID = 256
"""Grid side on which mask subtraction is computed."""
MIN_STEP = 2.0
"""Smallest spacing of kept gesture samples, sketch pixels."""
ERASER_RADIUS = 10.0
"""Eraser reach, sketch pixels."""
MIN_LASSO_AREA = 16.0
"""Lassos enclosing less area (sketch pixels squared) are ignored as slips."""
TOOLS = ("mask_add", "mask_sub", "stroke", "eraser")


def point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance of point ``p`` ((2,)) to each segment ``a[i] -> b[i]`` ((n, 2) each) -> (n,) float64."""
    p, a, b = (np.asarray(x, np.float64) for x in (p, a, b))
    d = b - a
    dd = np.einsum("ij,ij->i", d, d)
    t = np.clip(np.einsum("ij,ij->i", p - a, d) / np.where(dd > 0, dd, 1.0), 0.0, 1.0)
    return np.linalg.norm(a + t[:, None] * d - p, axis=1)


def points_in_polygon(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Even-odd test of ``points`` ((m, 2)) against ``polygon`` ((k, 2), closed implicitly) -> (m,) bool."""
    q = np.asarray(points, np.float64).reshape(-1, 2)
    a = np.asarray(polygon, np.float64).reshape(-1, 2)
    b = np.roll(a, -1, axis=0)
    x, y = q[:, 0:1], q[:, 1:2]  # (m, 1) against edges (k,)
    crosses = (a[:, 1] > y) != (b[:, 1] > y)
    dy = np.where(b[:, 1] != a[:, 1], b[:, 1] - a[:, 1], 1.0)
    xi = a[:, 0] + (y - a[:, 1]) * (b[:, 0] - a[:, 0]) / dy
    return (np.count_nonzero(crosses & (x < xi), axis=1) % 2).astype(bool)


def _polygon_area(p: np.ndarray) -> float:
    x, y = p[:, 0], p[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def arrowhead(polyline: np.ndarray, size: float = 10.0) -> np.ndarray | None:
    """(3, 2) float64 triangle (tip, left, right) marking the tip end of ``polyline`` ((m, 2)).

    The direction is that of the last ``size`` pixels of the line; None when
    the line has no length.
    """
    p = np.asarray(polyline, np.float64).reshape(-1, 2)
    if len(p) < 2:
        return None
    tip = p[-1]
    dist = np.linalg.norm(p - tip, axis=1)
    far = np.nonzero(dist >= size)[0]
    base = p[far[-1]] if len(far) else p[0]
    d = tip - base
    n = float(np.linalg.norm(d))
    if n == 0:
        return None
    d /= n
    side = np.array([-d[1], d[0]])
    back = tip - d * size
    return np.stack([tip, back + side * size * 0.5, back - side * size * 0.5])


class Gesture:
    """What the sketch panel's tools share: panel pixels to sketch pixels, and the gesture's samples.

    A subclass has ``panel_size`` (the panel's side in screen pixels) and ``_points`` (the
    gesture's kept samples, sketch pixels).
    """

    panel_size: float
    _points: list

    @property
    def scale(self) -> float:
        """Sketch pixels per panel pixel."""
        return SKETCH_SIZE / float(self.panel_size)

    @property
    def active(self) -> bool:
        """Whether a gesture is in progress (between press and release)."""
        return bool(self._points)

    @property
    def preview(self) -> np.ndarray:
        """(n, 2) float64 sketch-pixel samples of the gesture in progress (empty when none)."""
        return np.array(self._points, np.float64).reshape(-1, 2)

    def _sample(self, x: float, y: float) -> tuple[float, float]:
        """Panel pixels -> sketch pixels."""
        return (float(x) * self.scale, float(y) * self.scale)

    def _keep(self, p: tuple[float, float]) -> None:
        """Append ``p`` to the gesture when it lies ``MIN_STEP`` or more from the last kept sample."""
        if np.hypot(p[0] - self._points[-1][0], p[1] - self._points[-1][1]) >= MIN_STEP:
            self._points.append(p)


@dataclass
class SketchTools(Gesture):
    """The active tool and the gesture in progress over one view's sketch (see the module doc).

    sketch : the sketch shown (the session's, or an empty one in ``view``)
    panel_size : side of the panel in screen pixels
    """

    view: View = field(default_factory=View)
    sketch: Sketch | None = None
    tool: str = "mask_add"
    panel_size: float = SKETCH_SIZE
    _points: list = field(default_factory=list)
    _erasing: Sketch | None = None
    _erase_mask: bool = False
    _source: tuple = (None, None, False)  # ``show``'s last sketch, outline, stale (sketches never change)

    def __post_init__(self):
        self.set_tool(self.tool)
        if self.sketch is None:
            self.sketch = Sketch((SKETCH_SIZE, SKETCH_SIZE), self.view)

    # -- set-up -------------------------------------------------------------------
    def set_tool(self, tool: str) -> None:
        if tool not in TOOLS:
            raise ValueError(f"unknown sketch tool {tool!r}; known: {', '.join(TOOLS)}")
        self.tool = tool
        self._points, self._erasing = [], None

    def show(
        self, sketch: Sketch | None, view: View, outline: np.ndarray | None = None, stale: bool = False
    ) -> None:
        """Show the session's ``sketch`` of ``view`` (None: an empty sketch); drops any gesture.

        outline : (n, n) bool, the hair's outline in ``view``, or None: the mask of a sketch
            that has none, or with ``stale`` the mask instead of the sketch's own (a mask drawn
            before the hair changed in another view; the strokes stay; module doc)
        """
        key = (sketch, outline, stale)
        same = all(a is b for a, b in zip(key, self._source, strict=True))
        if sketch is None or view != self.view or not same:
            self._source = key  # scaled once per sketch and outline
            base = (sketch or Sketch((SKETCH_SIZE, SKETCH_SIZE), view)).scaled_to(SKETCH_SIZE)
            if (stale or not base.mask) and outline is not None and np.any(outline):
                g = SKETCH_SIZE / np.shape(outline)[0]
                start = tuple(r * g for r in mask_to_polygons(np.asarray(outline, bool)))
                base = Sketch(base.image_size, base.view, start, base.strokes)
            self.sketch = base
        self.view = view
        self._points, self._erasing = [], None

    @property
    def shown(self) -> Sketch:
        """What the panel draws now: the sketch, with the eraser's removals so far."""
        return self._erasing if self._erasing is not None else self.sketch

    # -- events -------------------------------------------------------------------------
    def press(self, x: float, y: float) -> None:
        p = self._sample(x, y)
        self._points = [p]
        if self.tool == "eraser":
            self._erase_mask = not _near_strokes(self.sketch.strokes, np.array(p)).any()
            self._erasing = self._erase(self.sketch, np.array(p), self._erase_mask)

    def drag(self, x: float, y: float) -> None:
        if not self._points:
            return
        p = self._sample(x, y)
        if self.tool == "eraser":
            self._points.append(p)
            self._erasing = self._erase(self._erasing, np.array(p), self._erase_mask)
        else:
            self._keep(p)

    def release(self, x: float, y: float) -> Sketch | None:
        """End the gesture; returns the new sketch to record, or None when nothing changed."""
        if not self._points:
            return None
        self.drag(x, y)
        pts, erased = self.preview, self._erasing
        self._points, self._erasing = [], None
        new = None
        if self.tool == "eraser":
            changed = erased is not None and (
                len(erased.mask) != len(self.sketch.mask) or len(erased.strokes) != len(self.sketch.strokes)
            )
            new = erased if changed else None
        elif self.tool == "stroke":
            if len(pts) >= 2:
                new = self.sketch.with_strokes((*self.sketch.strokes, pts))
        elif len(pts) >= 3 and _polygon_area(pts) >= MIN_LASSO_AREA:
            new = self._add(pts) if self.tool == "mask_add" else self._subtract(pts)
        if new is not None:
            self.sketch = new
        return new

    # -- edits ----------------------------------------------------------------------------
    def _with(self, mask=None, strokes=None) -> Sketch:
        s = self.sketch
        return Sketch(
            s.image_size,
            s.view,
            s.mask if mask is None else tuple(mask),
            s.strokes if strokes is None else strokes,
        )

    def _add(self, polygon: np.ndarray) -> Sketch:
        return self._with(mask=(*self.sketch.mask, polygon))

    def _subtract(self, polygon: np.ndarray) -> Sketch | None:
        g = MASK_GRID / SKETCH_SIZE
        shape = (MASK_GRID, MASK_GRID)
        old = fill_polygons([p * g for p in self.sketch.mask], shape)
        cut = old & ~fill_polygons([polygon * g], shape)
        if np.array_equal(cut, old):
            return None
        return self._with(mask=tuple(r / g for r in mask_to_polygons(cut)))

    @staticmethod
    def _erase(sketch: Sketch, p: np.ndarray, mask: bool) -> Sketch:
        """``sketch`` without the strokes (``mask`` False) or mask polygons (True) near ``p``."""
        if not mask:
            near = _near_strokes(sketch.strokes, p)
            if not near.any():
                return sketch
            keep = tuple(s for s, n in zip(sketch.strokes, near, strict=True) if not n)
            return Sketch(sketch.image_size, sketch.view, sketch.mask, keep)
        keep_m = tuple(
            m
            for m in sketch.mask
            if not points_in_polygon(p[None], m)[0]
            and point_segment_distance(p, m, np.roll(m, -1, axis=0)).min() > ERASER_RADIUS
        )
        if len(keep_m) == len(sketch.mask):
            return sketch
        return Sketch(sketch.image_size, sketch.view, keep_m, sketch.strokes)


def _near_strokes(strokes, p: np.ndarray) -> np.ndarray:
    """(len(strokes),) bool: which strokes pass within ERASER_RADIUS of ``p`` ((2,))."""
    return np.array(
        [point_segment_distance(p, s[:-1], s[1:]).min() <= ERASER_RADIUS for s in strokes], dtype=bool
    )
