"""V2VNet losses (paper section 4.1, Eqs. L_ori and L_Gv).

Definitions (fields ``(B, 3, D, H, W)``, see :mod:`hairsketch.models.v2vnet`):

* Invisible voxels Gamma of the current view: the occupied cells
  (``|v|^2 >= 0.5``) of the ROTATED INPUT R(Y) that are not the front-most
  occupied cell of their pixel column (the one :func:`visible_index` picks:
  largest ``d``, the camera is at +z). Stored in advance as a (B, D, H, W)
  bool mask; columns with one occupied cell contribute nothing.
* ``ori_loss = sum_{i in Gamma} |Y*_i - R(Y)_i|^2`` (the squared norm of the
  3-vector difference per voxel), divided by the batch size
  (``reduction="sum"``, default: the paper's unnormalized sum per sample, for
  which zeta = 0.1 is given) or by ``|Gamma|`` over the batch (``"mean"``,
  the mean squared vector error per invisible voxel; 0 when Gamma is empty).
  R(Y) is a constant (detached).
* ``L_Gv = L_Gd + zeta * L_ori`` with L_Gd the O2VNet generator loss of
  :func:`hairsketch.models.o2v_losses.o2v_generator_loss` (the same weights;
  ``with_projection=False`` drops its projection and Laplacian terms, as in
  the paper's V2VNet / Delanoy ablation) and zeta = 0.1.
* The critic is the O2VNet one: train it with
  :func:`hairsketch.models.o2v_losses.o2v_critic_loss`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import torch

from hairsketch.models.o2v_losses import o2v_generator_loss, visible_index

__all__ = ["invisible_index", "ori_loss", "v2v_generator_loss"]

Critic = Callable[..., torch.Tensor]


def _occupancy(x: torch.Tensor, name: str) -> torch.Tensor:
    if x.ndim == 5 and x.shape[1] == 3 and x.is_floating_point():
        return x.detach().square().sum(1) >= 0.5
    if x.ndim == 4 and x.dtype == torch.bool:
        return x
    raise ValueError(
        f"{name}: expected a (B, 3, D, H, W) float field or a (B, D, H, W) bool occupancy, "
        f"got {tuple(x.shape)} {x.dtype}"
    )


def invisible_index(field_or_occupancy: torch.Tensor) -> torch.Tensor:
    """Occupied voxels hidden behind the front-most one of their pixel column.

    field_or_occupancy : (B, 3, D, H, W) float field or (B, D, H, W) bool
    occupancy. Returns Gamma as a (B, D, H, W) bool mask (same device), to
    compute once per sample and pass to :func:`ori_loss`.
    """
    occ = _occupancy(field_or_occupancy, "invisible_index")
    _, d, h, w = occ.shape
    index, valid = visible_index(occ)
    front = torch.where(valid, index // (h * w), d)  # no occupied cell: nothing is behind
    depth = torch.arange(d, device=occ.device).view(1, d, 1, 1)
    return occ & (depth < front.unsqueeze(1))


def ori_loss(
    pred: torch.Tensor, rotated_input: torch.Tensor, index: torch.Tensor, reduction: str = "sum"
) -> torch.Tensor:
    """L_ori (module docstring); scalar.

    pred, rotated_input : (B, 3, D, H, W); index : (B, D, H, W) bool, the
    :func:`invisible_index` mask.
    """
    if pred.ndim != 5 or pred.shape[1] != 3 or pred.shape != rotated_input.shape:
        raise ValueError(
            f"ori_loss: pred {tuple(pred.shape)} and rotated_input {tuple(rotated_input.shape)} "
            "must both be (B, 3, D, H, W)"
        )
    if index.dtype != torch.bool or tuple(index.shape) != (pred.shape[0], *pred.shape[2:]):
        raise ValueError(
            f"ori_loss: index must be a (B, D, H, W) = {(pred.shape[0], *pred.shape[2:])} bool mask, "
            f"got {tuple(index.shape)} {index.dtype}"
        )
    m = index.unsqueeze(1).to(pred.dtype)
    total = ((pred - rotated_input.detach()).square() * m).sum()
    if reduction == "sum":
        return total / pred.shape[0]
    if reduction == "mean":
        return total / m.sum().clamp(min=1.0)
    raise ValueError(f"ori_loss: unknown reduction {reduction!r} (use 'sum' or 'mean')")


def v2v_generator_loss(
    critic: Critic,
    fake: torch.Tensor,
    real: torch.Tensor,
    rotated: torch.Tensor,
    orientation: torch.Tensor | None = None,
    sketch: torch.Tensor | None = None,
    *,
    invisible: torch.Tensor | None = None,
    with_projection: bool = True,
    zeta: float = 0.1,
    ori_reduction: str = "sum",
    **o2v_kwargs: Any,
) -> torch.Tensor:
    """L_Gv = L_Gd + zeta * L_ori (module docstring); scalar.

    fake (Y*, the generator output), real (the true field), rotated (R(Y),
    the generator's field input) : (B, 3, D, H, W); orientation (Lambda*),
    sketch (I_S) : (B, 2, S, S), needed when ``with_projection``.
    ``invisible`` defaults to :func:`invisible_index` of ``rotated``.
    ``o2v_kwargs`` go to :func:`o2v_generator_loss` (``index``, ``valid``,
    the regions, ``iota`` ... ``epsilon``, the critic layers).
    """
    if rotated.shape != fake.shape:
        raise ValueError(
            f"v2v_generator_loss: rotated {tuple(rotated.shape)} and fake {tuple(fake.shape)} differ"
        )
    if invisible is None:
        invisible = invisible_index(rotated)
    loss = o2v_generator_loss(
        critic, fake, real, orientation, sketch, with_projection=with_projection, **o2v_kwargs
    )
    return loss + zeta * ori_loss(fake, rotated, invisible, ori_reduction)
