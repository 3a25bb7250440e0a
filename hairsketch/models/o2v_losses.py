"""O2VNet losses (paper section 3.2, Eqs. L_proj1, L_proj2, L_lap, L_Gd).

Definitions (fields ``(B, 3, D, H, W)``, see :mod:`hairsketch.models.o2vnet`):

* Visible voxel of a pixel column ``(h, w)``: the occupied cell
  (``|v|^2 >= 0.5``) of largest ``d`` (the camera is at +z), taken from the
  TRUE field and stored in advance as a flat index ``d * H * W + h * W + w``.
* ``Proj(Y)`` : (B, 2, H, W), the ``(x, y)`` components of ``Y`` at the
  visible voxels, zero in columns with no occupied cell. 2D maps are in world
  ``(x, y)`` axes, so no sign flip. At half resolution the 64 px projection is
  upsampled to the 128 px target by 2 x 2 repetition (nearest).
* ``proj_loss`` over region R (target pixels where the region mask is set
  AND the column has a visible voxel): ``sum_{i in R} |Proj(Y)_i - T_i|^2``
  divided by ``|R|`` (``reduction="mean"``, default) or by the batch size
  (``"sum"``, the paper's unnormalized sum per sample). L_proj1: T = Lambda,
  R = its valid pixels; L_proj2: T = sketch map I_S, R = its stroke pixels.
* ``laplacian(Y)_i = 1/|N_i| sum_{j in N_i} (v_j - v_i)`` with N_i the (up
  to 6) face neighbours inside the volume; ``laplacian_loss = sum_i
  |lap(Y)_i - lap(Y~)_i|^2`` per sample, averaged over the batch (default
  ``"sum"``, the paper's; the weight 2e-5 assumes it) or a mean over cells.
* Content / style: the S2ONet definitions of :mod:`hairsketch.models.losses`
  with the spatial dims ``D*H*W`` flattened into M; ``content(0)`` is
  ``1/2 mean_{b, cell} |fake - real|^2``.
* ``L_Gd = -mean D(fake) + iota content + kappa style + gamma L_proj1 +
  delta L_proj2 + epsilon L_lap`` (iota 0.01, kappa 5, gamma 0.1, delta 0.5,
  epsilon 2e-5, the paper's pairing); ``with_projection=False`` drops the
  last three terms.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import torch
import torch.nn.functional as F

from hairsketch.models.losses import (
    CONTENT_LAYERS,
    STYLE_LAYERS,
    content_loss,
    critic_loss,
    gradient_penalty,
    style_loss,
)

__all__ = [
    "laplacian",
    "laplacian_loss",
    "o2v_critic_loss",
    "o2v_generator_loss",
    "o2v_gradient_penalty",
    "proj_loss",
    "projection",
    "visible_index",
]

Critic = Callable[..., torch.Tensor]


def visible_index(field_or_occupancy: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Front-most occupied voxel per pixel column.

    field_or_occupancy : (B, 3, D, H, W) float field or (B, D, H, W) bool.
    Returns ``index`` (B, H, W) int64 into the flattened D*H*W (0 where
    invalid) and ``valid`` (B, H, W) bool.
    """
    x = field_or_occupancy
    if x.ndim == 5 and x.shape[1] == 3 and x.is_floating_point():
        occ = x.detach().square().sum(1) >= 0.5
    elif x.ndim == 4 and x.dtype == torch.bool:
        occ = x
    else:
        raise ValueError(
            f"visible_index: expected (B, 3, D, H, W) field or (B, D, H, W) bool, got {tuple(x.shape)}"
        )
    _, d, h, w = occ.shape
    depth = torch.arange(d, device=occ.device).view(1, d, 1, 1)
    front = torch.where(occ, depth, -1).amax(1)
    valid = front >= 0
    pix = torch.arange(h * w, device=occ.device).view(1, h, w)
    index = torch.where(valid, front.clamp(min=0) * h * w + pix, 0)
    return index, valid


def projection(pred: torch.Tensor, index: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    """``(x, y)`` of ``pred`` (B, 3, D, H, W) at ``index`` (B, H, W).

    Returns (B, 2, H, W), zero where not ``valid``.
    """
    b, c, d, h, w = pred.shape
    if c != 3 or tuple(index.shape) != (b, h, w) or tuple(valid.shape) != (b, h, w):
        raise ValueError(
            f"projection: shapes {tuple(pred.shape)}, {tuple(index.shape)}, {tuple(valid.shape)} disagree"
        )
    flat = pred[:, :2].reshape(b, 2, d * h * w)
    g = flat.gather(2, index.reshape(b, 1, h * w).expand(b, 2, h * w)).reshape(b, 2, h, w)
    return g * valid.unsqueeze(1).to(g.dtype)


def _upsample(x: torch.Tensor, size: int) -> torch.Tensor:
    k = size // x.shape[-1]
    if k * x.shape[-1] != size:
        raise ValueError(f"proj_loss: target side {size} is not a multiple of {x.shape[-1]}")
    return x.repeat_interleave(k, -2).repeat_interleave(k, -1) if k > 1 else x


def proj_loss(
    pred: torch.Tensor,
    index: torch.Tensor,
    valid: torch.Tensor,
    target_map: torch.Tensor,
    region: torch.Tensor,
    reduction: str = "mean",
    normalized: bool = False,
) -> torch.Tensor:
    """Projection loss (module docstring); scalar.

    target_map : (B, 2, S, S); region : (B, S, S) bool, S a multiple of H.
    normalized : compare the *direction* of the projected ``(x, y)``,
      ``xy / sqrt(|xy|^2 + 1e-6)``, with the map instead of the raw components.
      An orientation map stores unit 2D directions, while the ``(x, y)`` of a
      unit 3D tangent is shorter by the cosine of its elevation; the raw form
      (the paper's equation, the default) pulls every visible voxel toward
      the image plane.
    """
    proj = projection(pred, index, valid)
    if normalized:
        proj = proj * torch.rsqrt(proj.square().sum(1, keepdim=True) + 1e-6)
    proj = _upsample(proj, target_map.shape[-1])
    if proj.shape != target_map.shape or tuple(region.shape) != (proj.shape[0], *proj.shape[2:]):
        raise ValueError(
            f"proj_loss: target {tuple(target_map.shape)} / region {tuple(region.shape)} do not fit"
        )
    r = (region.bool() & _upsample(valid, target_map.shape[-1])).to(proj.dtype)
    total = ((proj - target_map).square().sum(1) * r).sum()
    if reduction == "sum":
        return total / proj.shape[0]
    if reduction == "mean":
        return total / r.sum().clamp(min=1.0)
    raise ValueError(f"proj_loss: unknown reduction {reduction!r}")


def laplacian(field: torch.Tensor) -> torch.Tensor:
    """Umbrella Laplacian over the in-volume face neighbours; (B, C, D, H, W) -> same."""
    if field.ndim != 5:
        raise ValueError(f"laplacian: expected (B, C, D, H, W), got {tuple(field.shape)}")
    p = F.pad(field, (1, 1, 1, 1, 1, 1))
    ones = F.pad(torch.ones_like(field[:1, :1]), (1, 1, 1, 1, 1, 1))
    total = torch.zeros_like(field)
    count = torch.zeros_like(field[:1, :1])
    d, h, w = field.shape[2:]
    for dim in (2, 3, 4):
        for off in (0, 2):
            sl = [slice(None), slice(None), slice(1, 1 + d), slice(1, 1 + h), slice(1, 1 + w)]
            sl[dim] = slice(off, off + field.shape[dim])
            total = total + p[tuple(sl)]
            count = count + ones[tuple(sl)]
    return total / count - field


def laplacian_loss(pred: torch.Tensor, target: torch.Tensor, reduction: str = "sum") -> torch.Tensor:
    """``sum_i |lap(pred)_i - lap(target)_i|^2`` averaged over the batch
    (``"sum"``) or over all entries (``"mean"``); scalar."""
    if pred.shape != target.shape:
        raise ValueError(f"laplacian_loss: shapes {tuple(pred.shape)} and {tuple(target.shape)} differ")
    sq = (laplacian(pred) - laplacian(target.detach())).square()
    if reduction == "sum":
        return sq.sum() / pred.shape[0]
    if reduction == "mean":
        return sq.mean()
    raise ValueError(f"laplacian_loss: unknown reduction {reduction!r}")


def _flat(feats: Sequence[torch.Tensor]) -> list[torch.Tensor]:
    return [f.flatten(2).unsqueeze(-1) for f in feats]


def o2v_gradient_penalty(
    critic: Critic, real: torch.Tensor, fake: torch.Tensor, weight: float = 10.0
) -> torch.Tensor:
    """WGAN-GP penalty of the unconditional field critic (``losses.gradient_penalty``)."""
    return gradient_penalty(critic, real, fake, None, weight)


def o2v_critic_loss(
    critic: Critic, real: torch.Tensor, fake: torch.Tensor, gp_weight: float = 10.0
) -> torch.Tensor:
    """``mean D(fake) - mean D(real) + gradient penalty`` (``losses.critic_loss``); scalar."""
    return critic_loss(critic, real, fake, None, gp_weight)


def o2v_generator_loss(
    critic: Critic,
    fake: torch.Tensor,
    real: torch.Tensor,
    orientation: torch.Tensor | None = None,
    sketch: torch.Tensor | None = None,
    *,
    index: torch.Tensor | None = None,
    valid: torch.Tensor | None = None,
    orientation_region: torch.Tensor | None = None,
    sketch_region: torch.Tensor | None = None,
    with_projection: bool = True,
    proj_normalized: bool = False,
    iota: float = 0.01,
    kappa: float = 5.0,
    gamma: float = 0.1,
    delta: float = 0.5,
    epsilon: float = 2e-5,
    content_layers: Sequence[int] = CONTENT_LAYERS,
    style_layers: Sequence[int] = STYLE_LAYERS,
) -> torch.Tensor:
    """L_Gd (module docstring); scalar.

    fake, real : (B, 3, D, H, W); orientation (Lambda), sketch (I_S) :
    (B, 2, S, S), needed when ``with_projection``. ``index, valid`` default
    to :func:`visible_index` of ``real``; the regions default to the pixels
    where the map is non-zero.
    """
    score, f_fake = critic(fake, return_features=True)
    with torch.no_grad():
        _, f_real = critic(real, return_features=True)
    f_fake, f_real = _flat(f_fake), _flat(f_real)
    loss = (
        -score.mean()
        + iota * content_loss(f_fake, f_real, content_layers)
        + kappa * style_loss(f_fake, f_real, style_layers)
    )
    if not with_projection:
        return loss
    if orientation is None or sketch is None:
        raise ValueError("o2v_generator_loss: with_projection needs orientation and sketch maps")
    if index is None or valid is None:
        index, valid = visible_index(real)
    if orientation_region is None:
        orientation_region = orientation.abs().sum(1) > 0
    if sketch_region is None:
        sketch_region = sketch.abs().sum(1) > 0
    return (
        loss
        + gamma * proj_loss(fake, index, valid, orientation, orientation_region, normalized=proj_normalized)
        + delta * proj_loss(fake, index, valid, sketch, sketch_region, normalized=proj_normalized)
        + epsilon * laplacian_loss(fake, real)
    )
