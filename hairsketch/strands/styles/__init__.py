"""Procedural hairstyles grown from the bust's scalp: the training data of the networks.

``generate_style(family, seed)`` returns ``(Strands, params)``; the same
family and seed give the same strands, bit for bit. See ``families.py`` for
the families and their documented parameter ranges.
"""

from __future__ import annotations

import zlib

import numpy as np

from hairsketch.core.frame import FULL
from hairsketch.core.strands import Strands
from hairsketch.strands.styles.families import FAMILIES, sample_params
from hairsketch.strands.styles.groom import clip_to_box

__all__ = ["FAMILIES", "GENERATOR_VERSION", "StyleError", "generate_style", "hair_color", "curl_record"]

#: 2: the draped, layered, tucked, windswept, cropped and curled families and
#: the lower hairlines of ``families_v2.py`` (the v1 families are unchanged, bit for bit).
GENERATOR_VERSION = 2

#: Hair colours (linear RGB) drawn per style, with per-strand variation.
PALETTE = {
    "black": (0.012, 0.009, 0.007),
    "dark_brown": (0.045, 0.026, 0.014),
    "brown": (0.12, 0.065, 0.03),
    "auburn": (0.22, 0.06, 0.02),
    "blonde": (0.52, 0.36, 0.17),
    "platinum": (0.7, 0.64, 0.52),
    "grey": (0.38, 0.37, 0.36),
}


#: How often each colour is drawn (relative weights).
PALETTE_WEIGHT = {
    "black": 0.22,
    "dark_brown": 0.24,
    "brown": 0.2,
    "auburn": 0.1,
    "blonde": 0.14,
    "platinum": 0.05,
    "grey": 0.05,
}


class StyleError(ValueError):
    """A bad argument to the style generator."""


def _family_key(name: str) -> int:
    return zlib.crc32(name.encode("utf-8"))


def hair_color(rng: np.random.Generator, n: int) -> tuple[str, np.ndarray]:
    """A palette colour name and (n, 3) float32 per-strand colours around it."""
    names = sorted(PALETTE)
    weights = np.array([PALETTE_WEIGHT[n] for n in names])
    name = names[int(rng.choice(len(names), p=weights / weights.sum()))]
    base = np.asarray(PALETTE[name], np.float64)
    jitter = rng.lognormal(0.0, 0.12, size=(n, 1)) * rng.lognormal(0.0, 0.03, size=(n, 3))
    return name, np.clip(base * jitter, 0.0, 1.0).astype(np.float32)


def generate_style(
    family: str, seed: int, n_strands: int = 10000, n_vertices: int = 100, bust=None
) -> tuple[Strands, dict]:
    """Grow one hairstyle of ``family`` from ``seed``.

    family : a key of :data:`FAMILIES`
    seed : any non-negative int; (family, seed) fixes the style exactly
    n_strands : strands to grow (>= 1); n_vertices : vertices per strand (>= 2), the
        most any strand has (strands leaving the volume are cut at its boundary)
    bust : the bust to grow on (``Bust.default()`` when None)
    returns : Strands in the canonical frame, and the sampled parameters (JSON-able)
    """
    if family not in FAMILIES:
        raise StyleError(f"unknown hairstyle family {family!r}; choose one of {sorted(FAMILIES)}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise StyleError(f"seed must be a non-negative integer, got {seed!r}")
    if isinstance(n_strands, bool) or not isinstance(n_strands, (int, np.integer)) or n_strands < 1:
        raise StyleError(f"n_strands must be a positive integer, got {n_strands!r}")
    if isinstance(n_vertices, bool) or not isinstance(n_vertices, (int, np.integer)) or n_vertices < 2:
        raise StyleError(f"n_vertices must be an integer >= 2, got {n_vertices!r}")
    if bust is None:
        from hairsketch.core.bust import Bust

        bust = Bust.default()
    spec = FAMILIES[family]
    ss = np.random.SeedSequence([int(seed), _family_key(family)])
    param_seq, groom_seq, color_seq = ss.spawn(3)
    params = sample_params(spec, np.random.default_rng(param_seq))
    recipe = spec.build(params)
    from hairsketch.strands.styles.build import grow_style
    from hairsketch.strands.styles.gather import grow_gathered

    grow = grow_gathered if spec.gather else grow_style
    curves, _ = grow(bust, recipe, np.random.default_rng(groom_seq), int(n_strands), int(n_vertices))
    color_name, colors = hair_color(np.random.default_rng(color_seq), len(curves))
    strands = clip_to_box(curves, colors, FULL)
    info = {
        "family": family,
        "seed": int(seed),
        "n_strands": int(n_strands),
        "n_vertices": int(n_vertices),
        "color": color_name,
        **params,
        **curl_record(params),
    }
    return strands, info


def curl_record(params: dict) -> dict:
    """The curl a style was grown with: ``curl_radius`` (world units, the displacement
    radius at full amplitude) and ``curl_frequency`` (turns or waves per world unit of
    strand length), both 0 for straight hair."""
    amp = float(params.get("curl", 0.0))
    period = float(params.get("curl_period", 0.0))
    if amp <= 0 or period <= 0:
        return {"curl_radius": 0.0, "curl_frequency": 0.0}
    return {"curl_radius": amp, "curl_frequency": 1.0 / period}
