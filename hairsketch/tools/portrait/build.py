"""A portrait's maps, and hair built from them (the image path and the strokes path).

:func:`portrait_maps` runs the whole preparation on a photo: read it
(:mod:`.image`), find the face and fit the alignment (:mod:`.align`, unless
one is given, e.g. corrected by hand), warp it into the sketch's frame at
:data:`WORK_SIZE` px, take the Gabor orientation there
(:mod:`.orientation`), the automatic mask (:mod:`.mask`), and bring both
down to the networks' 128 px, the orientation signed root to tip.

:func:`build_from_portrait` is the image path: the map and mask go
straight to O2VNet (+ bust depth), then growth, with the contour
constraint as for sketches (:func:`hairsketch.pipeline.build_from_orientation`);
the strands take the photo's hair colour (:func:`hair_color`, per-strand
variation kept).
:func:`portrait_sketch` is the strokes path's input: the portrait's mask as
polygons with the user's strokes, for the usual S2ONet build.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hairsketch.core.frame import IMAGE_SIZE, View
from hairsketch.tools.portrait import PortraitError
from hairsketch.tools.portrait.align import (
    Alignment,
    Face,
    align_photo,
    bust_face_box,
    detect_face,
    fit_photo,
    warp,
)
from hairsketch.tools.portrait.image import read_photo
from hairsketch.tools.portrait.mask import hair_mask
from hairsketch.tools.portrait.orientation import (
    crown_point,
    downsample_orientation,
    gabor_orientation,
    propagate_sign,
    sign_from_strokes,
    undirected_to_world,
)

__all__ = [
    "WORK_SIZE",
    "Located",
    "PortraitMaps",
    "locate",
    "map_with_strokes",
    "orientation_on_mask",
    "portrait_maps",
    "build_from_portrait",
    "hair_color",
    "portrait_sketch",
]

#: The side of the aligned frame the orientation and mask are computed at (4 x 128).
WORK_SIZE = 512


@dataclass
class PortraitMaps:
    """A prepared portrait. ``frame``/``cover``/``angle``/``confidence``/``frame_mask`` are
    (WORK_SIZE, WORK_SIZE) in the aligned frame; ``mask`` (128, 128) bool and ``orientation``
    (2, 128, 128) float32 (world x, y-up, root to tip, unit on the mask) are the networks'."""

    photo: np.ndarray
    face: Face | None
    alignment: Alignment
    view: View
    frame: np.ndarray
    cover: np.ndarray
    angle: np.ndarray
    confidence: np.ndarray
    frame_mask: np.ndarray
    mask: np.ndarray
    orientation: np.ndarray
    timings: dict
    note: str = ""

    @property
    def face_box_frame(self) -> np.ndarray | None:
        """(4,) the face box in WORK_SIZE frame pixels (the box of its corners), or None."""
        return None if self.face is None else _box_in_frame(self.face.box, self.alignment, WORK_SIZE)


def _box_in_frame(box: np.ndarray, alignment: Alignment, size: int) -> np.ndarray:
    l, t, r, b = box
    p = alignment.apply(np.array([[l, t], [r, t], [l, b], [r, b]], np.float64), size)
    return np.array([p[:, 0].min(), p[:, 1].min(), p[:, 0].max(), p[:, 1].max()])


@dataclass(frozen=True)
class Located:
    """A photo's first placement, before the user accepts it: the face (or None) and the alignment."""

    photo: np.ndarray
    face: Face | None
    alignment: Alignment
    note: str = ""


def locate(source, view: View = View()) -> Located:
    """Read ``source``, find the face and fit the alignment in ``view``; with no face, a first
    placement (:func:`~.align.fit_photo`) for the user to correct by hand, and a note saying so.
    Raises PortraitError for an unusable photo."""
    photo = read_photo(source)
    try:
        face = detect_face(photo)
    except PortraitError:
        return Located(photo, None, fit_photo(photo.shape), "no face found: place the photo by hand")
    return Located(photo, face, align_photo(face, view, photo), _face_note(face, photo))


def _face_note(face: Face, photo: np.ndarray) -> str:
    note = face.note
    h, w = photo.shape[:2]
    l, t, r, b = face.box
    if l < 0 or t < 0 or r > w or b > h:
        note = (note + "; " if note else "") + "the face touches the photo's edge: check the alignment"
    return note


def portrait_maps(
    source,
    view: View = View(),
    alignment: Alignment | None = None,
    mask: np.ndarray | None = None,
    passes: int = 1,
    progress=None,
) -> PortraitMaps:
    """Everything a build from ``source`` (a path, encoded bytes or an RGB array) needs (module doc).

    ``alignment``: use this one instead of the detected face's (e.g. corrected by hand; the
    automatic mask is then seeded from the face found in the photo, or, with none, from where
    the bust's face lies in the view, :func:`~.align.bust_face_box`); ``mask`` (128, 128)
    bool: use this hair mask instead of the automatic one. ``progress(stage)`` is called as
    each stage (align, orientation, mask, sign) begins. Raises PortraitError for an
    unusable photo.
    """
    import time

    times: dict[str, float] = {}
    t0 = time.perf_counter()
    photo = read_photo(source)
    times["read"] = time.perf_counter() - t0
    step = progress or (lambda stage: None)
    step("align")
    t0 = time.perf_counter()
    face = None
    note = ""
    if alignment is None:
        face = detect_face(photo)
        alignment = align_photo(face, view, photo)
        note = _face_note(face, photo)
    elif mask is None:  # a given alignment: the face (if any) only seeds the mask
        try:
            face = detect_face(photo)
        except PortraitError:
            note = "no face found: the mask is seeded from the bust's face; check it"
    frame, cover = warp(photo, alignment, WORK_SIZE)
    times["align"] = time.perf_counter() - t0
    step("orientation")
    t0 = time.perf_counter()
    angle, conf = gabor_orientation(frame, passes)
    times["orientation"] = time.perf_counter() - t0
    step("mask")
    t0 = time.perf_counter()
    if mask is None:
        if face is None:
            box = bust_face_box(view, WORK_SIZE)
        else:
            box = _box_in_frame(face.box, alignment, WORK_SIZE)
        frame_mask = hair_mask(frame, cover, box, conf, view)
        k = WORK_SIZE // IMAGE_SIZE
        small = frame_mask.reshape(IMAGE_SIZE, k, IMAGE_SIZE, k).mean((1, 3)) >= 0.5
    else:
        small = np.asarray(mask, bool)
        if small.shape != (IMAGE_SIZE, IMAGE_SIZE):
            raise PortraitError(f"a portrait mask must be {IMAGE_SIZE} x {IMAGE_SIZE}, got {small.shape}")
        frame_mask = np.kron(small, np.ones((WORK_SIZE // IMAGE_SIZE,) * 2, bool))
    times["mask"] = time.perf_counter() - t0
    step("sign")
    t0 = time.perf_counter()
    orientation = map_from_angles(angle, conf, frame_mask, small, view)
    times["sign"] = time.perf_counter() - t0
    return PortraitMaps(
        photo, face, alignment, view, frame, cover, angle, conf, frame_mask, small, orientation, times, note
    )


def map_from_angles(
    angle: np.ndarray, confidence: np.ndarray, frame_mask: np.ndarray, mask: np.ndarray, view: View = View()
) -> np.ndarray:
    """(WORK_SIZE,)*2 undirected angles and confidence -> the networks' (2, 128, 128) root-to-tip
    map on ``mask`` (the frame mask limits which pixels are averaged)."""
    small, strength = downsample_orientation(angle, confidence, frame_mask, IMAGE_SIZE)
    dirs = propagate_sign(small, strength, mask, crown_point(view, IMAGE_SIZE))
    return undirected_to_world(dirs)


def orientation_on_mask(portrait: dict, mask: np.ndarray, view: View, progress=None) -> np.ndarray:
    """(2, 128, 128) float32: a recorded portrait's root-to-tip map on the hair ``mask`` (128, 128)
    bool the user edited (Mask + / Mask -). The recorded map when the mask is the portrait's own;
    else the photo's Gabor orientation again, signed and averaged on the edited mask.

    portrait : a session State's portrait entry (``image``, ``alignment``, ``mask``, ``orientation``)
    """
    mask = np.asarray(mask, bool)
    if np.array_equal(mask, np.asarray(portrait["mask"], bool)):
        return np.asarray(portrait["orientation"], np.float32)
    if not mask.any():
        return np.zeros((2, *mask.shape), np.float32)
    a = Alignment(np.asarray(portrait["alignment"]))
    return portrait_maps(portrait["image"], view, a, mask=mask, progress=progress).orientation


def map_with_strokes(orientation: np.ndarray, sketch_map: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """(2, S, S) float32: the photo's map signed by the strokes near them
    (:func:`~.orientation.sign_from_strokes`), and the strokes' own tangents where they cross
    the mask (the user's strokes win over the photo on their own pixels)."""
    drawn = (np.abs(sketch_map).sum(0) > 0) & np.asarray(mask, bool)
    signed = sign_from_strokes(orientation, sketch_map, mask)
    return np.where(drawn, sketch_map, signed).astype(np.float32)


def build_from_portrait(
    maps: PortraitMaps,
    bust=None,
    o2v: str = "o2v",
    growth=None,
    progress=None,
    contour="default",
):
    """The image path: the portrait's map and mask -> O2VNet -> strands (a ``SingleView``)."""
    from hairsketch.models.contour import ContourConfig
    from hairsketch.pipeline import build_from_orientation

    contour = ContourConfig() if contour == "default" else contour
    res = build_from_orientation(maps.orientation, maps.mask, maps.view, bust, o2v, growth, progress, contour)
    res.strands = recolor(res.strands, hair_color(maps))
    return res


def recolor(strands, color: np.ndarray | None):
    """Strands whose mean colour is ``color`` (3,) linear RGB, per-strand variation kept."""
    if color is None or len(strands) == 0:
        return strands
    c = strands.colors.astype(np.float64)
    return strands.with_colors(np.clip(c * (np.asarray(color) / np.maximum(c.mean(0), 1e-6)), 0, 1))


def hair_color(maps: PortraitMaps) -> np.ndarray | None:
    """(3,) linear RGB: the median colour of the photo under the frame's hair mask, or None."""
    px = maps.frame[maps.frame_mask]
    if len(px) == 0:
        return None
    srgb = np.median(px.astype(np.float64), axis=0) / 255.0
    return np.where(srgb <= 0.04045, srgb / 12.92, ((srgb + 0.055) / 1.055) ** 2.4)


def portrait_sketch(maps: PortraitMaps, strokes=(), image_size: int = IMAGE_SIZE):
    """The strokes path: a Sketch in the portrait's view with its mask as polygons and
    ``strokes`` ((m, 2) pixel polylines at ``image_size``, root to tip)."""
    from hairsketch.core.sketch import Sketch, mask_to_polygons

    polys = mask_to_polygons(maps.mask)
    sketch = Sketch((IMAGE_SIZE, IMAGE_SIZE), maps.view, polys, ())
    return sketch.scaled_to(image_size).with_strokes(tuple(strokes))
