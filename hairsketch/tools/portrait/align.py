"""Face, landmarks, and the similarity that puts a photo on the bust in the sketch's view.

**Landmarks.** dlib's frontal face detector (HOG) finds the faces and its
5-point shape predictor (``shape_predictor_5_face_landmarks.dat`` of the
``face-recognition-models`` package, CC0) places, in this order: the outer
and inner corner of the eye on the image's right, the outer and inner
corner of the other eye, and the base of the nose. With several faces the
largest is used (near-ties: the detector's higher score) and :class:`Face` says
how many there were.

**The bust's landmarks** (:data:`BUST_LANDMARKS`) are the same five points,
defined once in the bust's frame: their ``x, y`` are where the 5-point model
puts them on the bust's own front render (512 px, :func:`landmarks_in_box`
on :data:`BUST_FACE_BOX`; its sculpted eyes are closed, and the model's
corners sit a few mm above and inside the eyelids' geometric corners), their
``z`` is the bust surface there. A photo of a head shaped
like the bust therefore aligns exactly.

**The fit** is the least-squares similarity (Umeyama: scale, rotation,
translation, no reflection) from the photo's landmarks to the bust's,
projected in the sketch's view, refined up to three times by finding the landmarks
again in the aligned frame (:func:`align_photo`): the 5-point model's
points move with the face's scale and tilt, and are consistent only at the
bust's own. :class:`Alignment` holds it as a (2, 3)
matrix from photo pixels to pixels of the 128 px sketch frame; other frame
sizes scale it (:meth:`Alignment.matrix_for`). Pixel coordinates follow
``frame.py``: pixel ``(c, r)`` covers ``[c, c+1) x [r, r+1)``; dlib's
integer points are pixel indices, so ``+0.5`` makes them centres.
"""

from __future__ import annotations

import functools
import importlib.util
import os
from dataclasses import dataclass

import numpy as np

from hairsketch.core.frame import FULL, IMAGE_SIZE, View
from hairsketch.tools.portrait import PortraitError, require

__all__ = [
    "Alignment",
    "BUST_LANDMARKS",
    "Face",
    "LANDMARK_MODEL",
    "adjust",
    "align_photo",
    "bust_face_box",
    "bust_landmarks_px",
    "detect_face",
    "fit_photo",
    "fit_similarity",
    "warp",
]

#: The five landmarks on the bust, world frame (module doc): eye on the image's right
#: (the bust's left, +x) outer and inner corner, the other eye's outer and inner corner, nose base.
BUST_LANDMARKS = np.array(
    [
        [0.0512, 1.7531, 0.0950],
        [0.0227, 1.7506, 0.0995],
        [-0.0462, 1.7526, 0.0950],
        [-0.0174, 1.7504, 0.0995],
        [0.0019, 1.6895, 0.1121],
    ]
)
BUST_LANDMARKS.flags.writeable = False
#: The landmark model file, in the ``face-recognition-models`` package (CC0).
LANDMARK_MODEL = "shape_predictor_5_face_landmarks.dat"
#: Faces are looked for in a copy of the photo at most this long.
DETECT_SIDE = 800
#: The side of the aligned frame the refinement passes work in (the bust render's).
REFINE_SIZE = 512
#: The face box (l, t, r, b) the detector finds on the bust's front render at REFINE_SIZE px:
#: the refinement runs the landmark model on it (jittered) in the aligned frame.
BUST_FACE_BOX = (203.0, 107.0, 329.0, 232.0)
#: The boxes the refinement averages over: (shift u, shift v) in box widths, and scale.
JITTER = tuple(
    (dx, dy, k) for dx, dy in ((0, 0), (-0.03, 0), (0.03, 0), (0, -0.03), (0, 0.03)) for k in (0.95, 1.05)
)


@dataclass(frozen=True)
class Face:
    """A detected face: box (4,) ``left, top, right, bottom`` and landmarks (5, 2) in photo
    pixels (centres), the detector's score, and how many faces the photo had."""

    box: np.ndarray
    landmarks: np.ndarray
    score: float
    count: int = 1

    @property
    def note(self) -> str:
        """A line for the user about the detection ('' when there is nothing to say)."""
        return f"{self.count} faces found; using the largest" if self.count > 1 else ""


@dataclass(frozen=True)
class Alignment:
    """A similarity from photo pixels to sketch-frame pixels: ``frame = matrix @ (u, v, 1)``,
    for the 128 px frame (see :meth:`matrix_for`)."""

    matrix: np.ndarray

    def __post_init__(self):
        m = np.array(self.matrix, np.float64).reshape(2, 3)
        if not np.all(np.isfinite(m)) or abs(np.linalg.det(m[:, :2])) < 1e-12:
            raise PortraitError("the alignment must be a finite, invertible 2 x 3 similarity")
        m.flags.writeable = False
        object.__setattr__(self, "matrix", m)

    def matrix_for(self, size: int) -> np.ndarray:
        """(2, 3) photo pixels -> pixels of a ``size`` px frame (same extent as the sketch's)."""
        return self.matrix * (size / IMAGE_SIZE)

    @property
    def scale(self) -> float:
        return float(np.sqrt(abs(np.linalg.det(self.matrix[:, :2]))))

    @property
    def angle(self) -> float:
        """Rotation in degrees (photo to frame, image axes)."""
        return float(np.degrees(np.arctan2(self.matrix[1, 0], self.matrix[0, 0])))

    def apply(self, points: np.ndarray, size: int = IMAGE_SIZE) -> np.ndarray:
        """Photo pixels (..., 2) -> frame pixels (..., 2) at ``size``."""
        m = self.matrix_for(size)
        return np.asarray(points, np.float64) @ m[:, :2].T + m[:, 2]

    def to_list(self) -> list[list[float]]:
        return self.matrix.tolist()


@functools.cache
def _models():
    dlib = require("dlib")
    spec = importlib.util.find_spec("face_recognition_models")  # its __init__ needs pkg_resources
    if spec is None or not spec.submodule_search_locations:
        require("face_recognition_models")
    path = os.path.join(list(spec.submodule_search_locations)[0], "models", LANDMARK_MODEL)
    if not os.path.isfile(path):
        raise PortraitError(f"the 'portrait' extra is incomplete: {path} is missing")
    return dlib.get_frontal_face_detector(), dlib.shape_predictor(path), dlib


def detect_face(rgb: np.ndarray, upsample: int = 0) -> Face:
    """The largest face of an (H, W, 3) uint8 photo and its five landmarks.

    Faces are looked for in a copy at most :data:`DETECT_SIDE` px long, at ``upsample``
    (0: faces of 80 px and up there), and once more upsampled when none is found.
    Among the faces within 10 % of the largest's area (the detector's sizes are
    coarse), the one with the highest score is taken.

    Raises :class:`PortraitError` when there is none (with the manual hint).
    """
    detector, predictor, dlib = _models()
    h, w = rgb.shape[:2]
    k = min(1.0, DETECT_SIDE / max(h, w))
    small = rgb if k == 1.0 else _resize(rgb, k)
    rects, scores, _ = detector.run(np.ascontiguousarray(small), upsample, 0.0)
    if len(rects) == 0 and upsample == 0:  # small faces: look again at twice the size
        rects, scores, _ = detector.run(np.ascontiguousarray(small), 1, 0.0)
    if len(rects) == 0:
        raise PortraitError(
            "no face found in the photo; use a frontal portrait, or place the photo by hand "
            "(the app's Import portrait: drag to move, wheel to scale, Ctrl+wheel to rotate)"
        )
    boxes = np.array([[r.left(), r.top(), r.right() + 1, r.bottom() + 1] for r in rects], np.float64) / k
    area = (boxes[:, 2] - boxes[:, 0]) * (boxes[:, 3] - boxes[:, 1])
    near_largest = area >= 0.9 * area.max()  # the detector's sizes are coarse: near-ties go by score
    best = int(np.argmax(np.where(near_largest, np.asarray(scores), -np.inf)))
    b = boxes[best]
    rect = dlib.rectangle(int(round(b[0])), int(round(b[1])), int(round(b[2])) - 1, int(round(b[3])) - 1)
    shape = predictor(np.ascontiguousarray(rgb), rect)
    pts = np.array([[p.x, p.y] for p in shape.parts()], np.float64) + 0.5
    return Face(b, pts, float(scores[best]), len(rects))


def landmarks_in_box(rgb: np.ndarray, box) -> np.ndarray:
    """(5, 2) the landmark model's points (pixel centres) in ``box`` (l, t, r, b), averaged over
    the :data:`JITTER` boxes: the model's points follow its box, and the mean is steadier
    than any one."""
    _, predictor, dlib = _models()
    l, t, r, b = (float(x) for x in box)
    c, half = np.array([(l + r) / 2, (t + b) / 2]), (r - l) / 2
    img = np.ascontiguousarray(rgb)
    out = []
    for dx, dy, k in JITTER:
        u, v, h = c[0] + dx * 2 * half, c[1] + dy * 2 * half, half * k
        rect = dlib.rectangle(int(round(u - h)), int(round(v - h)), int(round(u + h)), int(round(v + h)))
        out.append([[p.x, p.y] for p in predictor(img, rect).parts()])
    return np.mean(out, axis=0) + 0.5


def _resize(rgb: np.ndarray, k: float) -> np.ndarray:
    cv2 = require("cv2")
    h, w = rgb.shape[:2]
    return cv2.resize(rgb, (max(1, round(w * k)), max(1, round(h * k))), interpolation=cv2.INTER_AREA)


def bust_landmarks_px(view: View = View(), size: int = IMAGE_SIZE) -> np.ndarray:
    """(5, 2) float64: :data:`BUST_LANDMARKS` projected in ``view``, pixels of a ``size`` frame."""
    return FULL.world_to_pixel(view.apply(BUST_LANDMARKS), size)


def bust_face_box(view: View = View(), size: int = IMAGE_SIZE) -> np.ndarray:
    """(4,) ``l, t, r, b``: where a face aligned to the bust lies in ``view``, ``size`` px frame.

    :data:`BUST_FACE_BOX` (the detector's box on the bust's front render) kept at its offset
    from the landmarks' centre, which is projected in ``view``. Used to seed the mask when
    no face is found (a photo placed by hand, a side photo).
    """
    k = size / REFINE_SIZE
    box = np.asarray(BUST_FACE_BOX, np.float64) * k
    offset = (box[:2] + box[2:]) / 2 - bust_landmarks_px(View(), size).mean(0)
    half = (box[2:] - box[:2]) / 2
    c = bust_landmarks_px(view, size).mean(0) + offset
    return np.concatenate([c - half, c + half])


def fit_photo(shape: tuple) -> Alignment:
    """A first placement of a photo with no face found: centred, its longer side across the frame."""
    h, w = (int(v) for v in shape[:2])
    s = IMAGE_SIZE / max(h, w, 1)
    return Alignment(np.array([[s, 0.0, (IMAGE_SIZE - s * w) / 2], [0.0, s, (IMAGE_SIZE - s * h) / 2]]))


def fit_similarity(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """Least-squares similarity (no reflection) taking ``src`` (n, 2) to ``dst`` (n, 2): (2, 3)."""
    src, dst = np.asarray(src, np.float64), np.asarray(dst, np.float64)
    if src.shape != dst.shape or src.ndim != 2 or src.shape[1] != 2 or len(src) < 2:
        raise ValueError(f"fit_similarity needs two (n >= 2, 2) point sets, got {src.shape} and {dst.shape}")
    ms, md = src.mean(0), dst.mean(0)
    a, b = src - ms, dst - md
    var = (a**2).sum() / len(a)
    if var < 1e-12:
        raise PortraitError("the landmarks coincide; the alignment cannot be fitted")
    u, s, vt = np.linalg.svd(b.T @ a / len(a))
    d = np.diag([1.0, np.sign(np.linalg.det(u @ vt)) or 1.0])
    r = u @ d @ vt
    scale = float(np.trace(np.diag(s) @ d) / var)
    t = md - scale * r @ ms
    return np.column_stack([scale * r, t])


def align_photo(
    face: Face, view: View = View(), photo: np.ndarray | None = None, passes: int = 3
) -> Alignment:
    """The similarity from the face's landmarks to the bust's in ``view`` (128 px frame).

    With the ``photo``, the fit is refined ``passes`` times: the photo is warped into the
    frame at :data:`REFINE_SIZE` px by the current fit, where the face is upright and at the
    bust's own scale; the landmarks are found again there in the bust's own face box
    (:func:`landmarks_in_box`, as on the bust's render that defined :data:`BUST_LANDMARKS`),
    taken back to photo pixels, and fitted again; a later pass whose landmarks fit the
    bust's worse than the pass before (mean residual) is dropped, and ends the refinement.
    """
    target = bust_landmarks_px(view, IMAGE_SIZE)
    alignment = Alignment(fit_similarity(face.landmarks, target))
    residual = np.inf  # the detector's own fit is not comparable: the first pass is kept
    for _ in range(passes if photo is not None else 0):
        frame, _ = warp(photo, alignment, REFINE_SIZE)
        m = np.vstack([alignment.matrix_for(REFINE_SIZE), [0.0, 0.0, 1.0]])
        inv = np.linalg.inv(m)[:2]
        points = landmarks_in_box(frame, BUST_FACE_BOX) @ inv[:, :2].T + inv[:, 2]
        again = Alignment(fit_similarity(points, target))
        r = _residual(again, points, target)
        if r > residual:  # the landmarks agree less with the bust's: keep the last fit
            break
        alignment, residual = again, r
    return alignment


def _residual(alignment: Alignment, points: np.ndarray, target: np.ndarray) -> float:
    """Mean distance (128 px frame) between the fitted landmarks and the bust's."""
    return float(np.linalg.norm(alignment.apply(points) - target, axis=1).mean())


def adjust(
    alignment: Alignment,
    move: tuple[float, float] = (0.0, 0.0),
    scale: float = 1.0,
    rotate: float = 0.0,
    about: tuple[float, float] | None = None,
) -> Alignment:
    """A hand correction in the 128 px frame: scale by ``scale`` and rotate by ``rotate`` degrees
    (image axes) about ``about`` (default: the frame centre), then move by ``move`` pixels."""
    if not (np.isfinite(scale) and scale > 0):
        raise PortraitError(f"the alignment scale must be positive, got {scale!r}")
    c = np.asarray(about if about is not None else (IMAGE_SIZE / 2, IMAGE_SIZE / 2), np.float64)
    a = np.radians(rotate)
    r = scale * np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    t = c - r @ c + np.asarray(move, np.float64)
    m = alignment.matrix
    return Alignment(np.column_stack([r @ m[:, :2], r @ m[:, 2] + t]))


def warp(rgb: np.ndarray, alignment: Alignment, size: int) -> tuple[np.ndarray, np.ndarray]:
    """The photo in a ``size`` px sketch frame: (size, size, 3) uint8, and (size, size) bool,
    the frame pixels the photo covers. Shrinking by more than 2x area-filters the photo first."""
    cv2 = require("cv2")
    m = alignment.matrix_for(size)
    scale = float(np.sqrt(abs(np.linalg.det(m[:, :2]))))
    src = np.ascontiguousarray(rgb)
    if scale < 0.5:
        h, w = src.shape[:2]
        src = _resize(src, 2.0 * scale)
        # pixel edges scale exactly under an area resize (per axis, after rounding the size)
        m = m @ np.diag([w / src.shape[1], h / src.shape[0], 1.0])
    # cv2 maps pixel centres at integers; ours sit at +0.5
    shift = np.array([[1, 0, 0.5], [0, 1, 0.5], [0, 0, 1]], np.float64)
    unshift = np.array([[1, 0, -0.5], [0, 1, -0.5], [0, 0, 1]], np.float64)
    mc = (unshift @ np.vstack([m, [0, 0, 1]]) @ shift)[:2]
    flags = cv2.INTER_LINEAR
    out = cv2.warpAffine(src, mc, (size, size), flags=flags, borderMode=cv2.BORDER_REPLICATE)
    ones = np.full(src.shape[:2], 255, np.uint8)
    cover = cv2.warpAffine(ones, mc, (size, size), flags=cv2.INTER_NEAREST, borderValue=0) > 0
    return out, cover
