"""Portrait import: a photo aligned to the bust, its hair mask and orientation, hair built from it.

The paper's interface (section "User Interface") lets the user import a
portrait: it is aligned to the bust by face alignment, its hair is
segmented, and a dense orientation map is extracted; these maps go straight
into O2VNet (the *image path*), or the user draws strokes over the photo and
S2ONet takes over (the *strokes path*). This package builds that path from
offline libraries (the ``portrait`` extra: dlib with the CC0 5-point
landmark model of ``face-recognition-models``, OpenCV for GrabCut):

* :mod:`.image`: reading a photo safely (size limits, grey, alpha);
* :mod:`.align`: face and landmarks, the bust's landmarks in a view, the
  similarity fit and the warp into the sketch's frame;
* :mod:`.orientation`: the Gabor orientation, its confidence and the
  root-to-tip sign;
* :mod:`.mask`: the automatic hair mask;
* :mod:`.build`: :func:`portrait_maps` (all of the above) and
  :func:`build_from_portrait` (the image path).
"""

from __future__ import annotations

__all__ = ["PortraitError", "require"]


class PortraitError(ValueError):
    """A photo that cannot be used (not an image, too large, no face ...); the message says why."""


def require(module: str):
    """Import a module of the ``portrait`` extra, or raise :class:`PortraitError` naming the extra."""
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError:
        raise PortraitError(
            f"portrait import needs the 'portrait' extra ({module} is missing): "
            "pip install 'hairsketch[portrait]' or bin/setup portrait"
        ) from None
