"""Two growers to compare ours with: the simple baseline and a per-strand Python reference.

**The simple grower** is the growth that came before §4.3 (Chai et al. 2013,
Hair-GAN): the same tracer, roots, lift, step and bust handling as ours, but
a strand stops at a small turn (``SIMPLE_STOP_ANGLE``, 30°), there is no
mean-direction rule and no second pass. It is only a baseline.

**The reference grower** is our first pass written the plain way: one strand
at a time, one step at a time, in Python scalars (the same trilinear
interpolation, turn rule, second-order step, lift and push). It exists only
to measure what vectorization buys (``benchmarks/bench_growth.py``) and to
check the vectorized tracer against (``tests/test_growth.py``).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from hairsketch.core.strands import Strands
from hairsketch.strands.growth import (
    AB2_ANGLE,
    Collider,
    GrowthConfig,
    Volume,
    end_levels,
    grow_strands,
    scalp_start,
)

__all__ = ["SIMPLE_STOP_ANGLE", "reference_grow", "simple_config", "simple_grow_strands"]

#: The baseline's stop angle (degrees): growers before §4.3 stopped at small turns.
SIMPLE_STOP_ANGLE = 30.0


def simple_config(config: GrowthConfig | None = None) -> GrowthConfig:
    """``config`` (defaults when None) with the baseline's rules: 30° stop, no mean rule, no second pass."""
    return replace(config or GrowthConfig(), stop_angle=SIMPLE_STOP_ANGLE, mean_angle=None, second_pass=None)


def simple_grow_strands(field, bust=None, config: GrowthConfig | None = None) -> Strands:
    """The baseline grower (see the module doc); arguments as in :func:`grow_strands`."""
    return grow_strands(field, bust, simple_config(config))


# -- the per-strand reference ----------------------------------------------------------
def reference_grow(field, bust=None, config: GrowthConfig | None = None, limit: int | None = None) -> Strands:
    """Our first pass, one strand at a time in plain Python (see the module doc).

    limit : grow only the first ``limit`` roots (the timing extrapolates linearly)
    returns : the kept strands, as :func:`grow_strands` with ``second_pass=None`` returns
      them for the same roots
    """
    config = replace(config or GrowthConfig(), second_pass=None)
    if bust is None:
        from hairsketch.core.bust import Bust

        bust = Bust.default()
    vol = Volume(field, bust)
    roots, normals = scalp_start(bust, config)
    if limit is not None:
        roots, normals = roots[:limit], normals[:limit]
    collider = Collider(bust, config.bust_offset * vol.box.cell)
    sampler = _ScalarSampler(vol)
    min_vertices = max(int(math.ceil(config.min_length / config.step)) + 1, 2)
    out = []
    levels = (
        end_levels(np.arange(len(roots)), config) if config.end_level is not None else [None] * len(roots)
    )
    for root, normal, level in zip(roots, normals, levels, strict=True):
        pts, reached = _grow_one(sampler, collider, root, normal, config, vol.box.cell, vol.sdf_slack, level)
        if reached and len(pts) >= min_vertices:
            out.append(np.asarray(pts, dtype=np.float32))
    return Strands.from_list(out)


class _ScalarSampler:
    """The volume's trilinear sampling, one point at a time (the same tables and formulas)."""

    def __init__(self, vol: Volume):
        self.m = vol._m.astype(np.float64).tolist()
        self.c = vol._c.astype(np.float64).ravel().tolist()
        self.strides = [int(s) for s in vol._strides]
        self.table = vol._table.view(np.float32).reshape(-1, 4)
        self.valid = vol.valid_padded
        self.hi = [float(h) for h in vol._hi.ravel()]

    def __call__(self, p):
        """(field x, y, z, distance) and valid at world point p (3 floats)."""
        g = [self.c[k] + sum(self.m[k][i] * p[i] for i in range(3)) for k in range(3)]
        g = [min(max(g[k], 0.0), self.hi[k]) for k in range(3)]
        f = [math.floor(x) for x in g]
        t = [g[k] - f[k] for k in range(3)]
        base = sum(f[k] * self.strides[k] for k in range(3))
        sd, sh, _ = self.strides
        out = [0.0, 0.0, 0.0, 0.0]
        for i in (0, 1):
            for j in (0, 1):
                for k in (0, 1):
                    w = (t[0] if i else 1 - t[0]) * (t[1] if j else 1 - t[1]) * (t[2] if k else 1 - t[2])
                    row = self.table[base + i * sd + j * sh + k]
                    for ch in range(4):
                        out[ch] += w * float(row[ch])
        near = sum(math.floor(g[k] + 0.5) * self.strides[k] for k in range(3))
        return out, bool(self.valid[min(near, len(self.valid) - 1)])


def _unit3(v):
    n = math.sqrt(max(v[0] * v[0] + v[1] * v[1] + v[2] * v[2], 1e-30))
    return [v[0] / n, v[1] / n, v[2] / n]


def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _grow_one(sample, collider, root, normal, config: GrowthConfig, cell: float, slack: float, level=None):
    """One strand from ``root``: its vertices (list of 3-lists) and whether it reached a valid cell;
    ``level``: its end level (:func:`~hairsketch.strands.growth.end_levels`)."""
    h = config.step * cell
    cos_stop = math.cos(math.radians(config.stop_angle))
    cos_mean = -2.0 if config.mean_angle is None else math.cos(math.radians(config.mean_angle))
    cos_ab2 = math.cos(math.radians(AB2_ANGLE)) if config.second_order else 2.0
    max_lift = config.root_lift * cell + 1e-9
    p = [float(x) for x in np.float32(root)]
    vals, valid = sample(p)
    pts, reached, lifting, fresh = [p], valid, not valid, True
    prev, d_last, normal, lifted = list(map(float, normal)), [0.0, 0.0, 0.0], list(map(float, normal)), 0.0
    for _ in range(int(math.ceil(config.max_length / config.step))):
        v = vals[:3]
        n2 = _dot(v, v)
        d = _unit3(v)
        special = fresh or lifting
        cos = _dot(d, prev)
        if not lifting and (n2 < 1e-12 or (not special and cos < cos_stop)):
            break
        mean = not special and cos < cos_mean
        if mean:
            m = [d[i] + prev[i] for i in range(3)]
            if _dot(m, m) < 1e-12:  # an exact reversal has no mean
                break
            d = _unit3(m)
        c2 = _dot(d, d_last)
        if special or mean or c2 <= cos_ab2:
            step = d
        else:
            s = math.sqrt(max(2.5 - 1.5 * c2, 1e-6))
            step = [(1.5 * d[i] - 0.5 * d_last[i]) / s for i in range(3)]
        if lifting:
            step, d = normal, [0.0, 0.0, 0.0]
        q = [p[i] + h * step[i] for i in range(3)]
        v_p = vals[:3]
        vals, valid = sample(q)
        if vals[3] < collider.offset + slack:
            q = collider.push(np.array(q, dtype=np.float64).reshape(3, 1)).ravel().tolist()
            vals, valid = sample(q)
            step = _unit3([q[i] - p[i] for i in range(3)])
        if lifting:
            lifted += h
        if not (valid or (lifting and lifted + h <= max_lift)):
            if not lifting and config.end_level is not None:  # the sub-voxel last vertex
                a, b = math.sqrt(_dot(v_p, v_p)), math.sqrt(_dot(vals[:3], vals[:3]))
                t = min(max((a - level) / max(a - b, 1e-6), 0.0), 1.0) if a > b else 0.0
                if t > 0.05:
                    pts.append([p[i] + t * (q[i] - p[i]) for i in range(3)])
            break
        pts.append(q)
        reached |= valid
        fresh = fresh and lifting
        lifting = lifting and not valid
        p, prev, d_last = q, step, d
    return pts, reached
