"""The held-out evaluation styles: never drawn by a training set.

Style ``i`` of an evaluation with ``seed`` is family ``sorted(FAMILIES)[i % F]``
with seed ``HELD_OUT_SEED + 1000 * seed + i``. :data:`HELD_OUT_SEED` is
``2**32``: training sets draw 32-bit style seeds
(``SeedSequence.generate_state``), so they never meet these.
"""

from __future__ import annotations

__all__ = ["HELD_OUT_SEED", "held_out_styles"]

#: Held-out evaluation styles use seeds from here up (beyond every 32-bit training seed).
HELD_OUT_SEED = 2**32


def held_out_styles(n_styles: int, seed: int = 0, families=None) -> list[tuple[str, int]]:
    """The (family, seed) of each held-out style (see the module doc).

    families : the families to cycle through, sorted; by default generator 1's
        (``V1_FAMILIES``), so that the figures measured before generator 2's
        families existed stay reproducible; pass ``FAMILIES`` for all of them
    """
    from hairsketch.strands.styles.families_v2 import V1_FAMILIES

    fams = sorted(V1_FAMILIES if families is None else families)
    return [(fams[i % len(fams)], HELD_OUT_SEED + 1000 * int(seed) + i) for i in range(int(n_styles))]
