"""Point-cloud resampling to a fixed size: crop to a box, farthest-point sampling down, seeded repeats up.

The sampling itself is the env's (`gym_door.sensing`), so policy inputs are resampled exactly as the
recorded clouds were.
"""

import numpy as np
import torch
from torch import Tensor

from gym_door.sensing import farthest_point_sample, in_box

CropBox = tuple[tuple[float, float, float], tuple[float, float, float]]


def _validate_crop_box(crop_box: CropBox) -> tuple[np.ndarray, np.ndarray]:
    low, high = (np.asarray(corner, dtype=np.float64) for corner in crop_box)
    if low.shape != (3,) or high.shape != (3,) or not (np.isfinite(low).all() and np.isfinite(high).all()):
        raise ValueError(f"crop_box must be ((xmin, ymin, zmin), (xmax, ymax, zmax)) finite, got {crop_box}")
    if (low > high).any():
        raise ValueError(f"crop_box minimum exceeds its maximum: {crop_box}")
    return low, high


def resample_points(
    points: np.ndarray | Tensor,
    num_points: int,
    crop_box: CropBox | None = None,
    seed: int = 0,
) -> np.ndarray | Tensor:
    """Crops a cloud to a box and resamples it to exactly `num_points` points.

    More points than needed: farthest-point sampling (as DP3 and the paper do, for coverage without
    randomness). Fewer: all points are kept and `num_points - N` of them repeated, drawn by a generator
    seeded with `seed`, so the same input always gives the same output.

    Args:
        points: (N, 3) cloud [m], numpy array or tensor.
        num_points: number of points wanted, >= 1.
        crop_box: `((xmin, ymin, zmin), (xmax, ymax, zmax))` [m], inclusive; None keeps every point.
        seed: seed of the upsampling generator.

    Returns:
        (num_points, 3), a tensor (same dtype and device) for a tensor input, else a float32 array
        (farthest-point sampling rounds to float32 either way).

    Raises:
        ValueError: for a wrong shape, NaN/inf, an empty cloud, or a crop box that keeps no point.
    """
    if num_points < 1:
        raise ValueError(f"num_points must be >= 1, got {num_points}")
    as_tensor = isinstance(points, Tensor)
    array = points.detach().cpu().double().numpy() if as_tensor else np.asarray(points, dtype=np.float64)
    if array.ndim != 2 or array.shape[1] != 3:
        raise ValueError(f"points must be (N, 3), got shape {array.shape}")
    if array.shape[0] == 0:
        raise ValueError("points is empty: nothing to resample")
    if not np.isfinite(array).all():
        raise ValueError(f"points contain NaN or inf ({int((~np.isfinite(array)).sum())} values)")
    if crop_box is not None:
        low, high = _validate_crop_box(crop_box)
        array = array[in_box(array, low, high)]
        if array.shape[0] == 0:
            raise ValueError(f"no point lies inside crop_box {crop_box}")

    if array.shape[0] != num_points:
        array = farthest_point_sample(array, num_points, np.random.default_rng(seed))
    if as_tensor:
        return torch.from_numpy(np.asarray(array)).to(device=points.device, dtype=points.dtype)
    return array.astype(np.float32)


def occlude_spheres(
    points: Tensor, labels: Tensor, centres: Tensor, radii: Tensor, min_visible: int = 16
) -> tuple[Tensor, Tensor]:
    """Hides each cloud's points inside a sphere, as an arm between the camera and the handle does.

    A training-time augmentation: hidden points are replaced by copies of visible ones drawn at random (torch's
    global generator), so the batch keeps its shape and each cloud only points it would show. A cloud with
    fewer than `min_visible` points left outside its sphere is returned unchanged.

    Args:
        points: (B, N, 3) clouds [m]. labels: (B, N) per-point labels, carried with their points.
        centres: (B, 3) sphere centres [m]. radii: (B,) sphere radii [m] (0 hides nothing).
        min_visible: fewest points (>= 1) a cloud must keep to be occluded.

    Returns:
        (B, N, 3) clouds and (B, N) labels.
    """
    _check_clouds(points, labels)
    if centres.shape != (points.shape[0], 3) or radii.shape != points.shape[:1]:
        raise ValueError(
            f"centres must be ({points.shape[0]}, 3) and radii ({points.shape[0]},), got "
            f"{tuple(centres.shape)} and {tuple(radii.shape)}"
        )
    return _hide(points, labels, (points - centres[:, None]).norm(dim=-1) < radii[:, None], min_visible)


def cut_clouds(
    points: Tensor, labels: Tensor, normals: Tensor, offsets: Tensor, min_visible: int = 16
) -> tuple[Tensor, Tensor]:
    """Hides each cloud's points beyond planes, as the image's edge cuts a door seen only in part.

    A training-time augmentation, like `occlude_spheres`: a point p of cloud `b` is hidden when
    p . normals[b, k] > offsets[b, k] for some plane k, and hidden points are replaced by copies of the others
    (torch's global generator). A cloud with fewer than `min_visible` points left is returned unchanged.

    Args:
        points: (B, N, 3) clouds [m]. labels: (B, N) per-point labels, carried with their points.
        normals: (B, K, 3) unit normals of the planes, pointing to the hidden side.
        offsets: (B, K) the planes' offsets [m] along their normals (+inf hides nothing).
        min_visible: fewest points (>= 1) a cloud must keep to be cut.

    Returns:
        (B, N, 3) clouds and (B, N) labels.
    """
    _check_clouds(points, labels)
    batch = points.shape[0]
    if normals.ndim != 3 or normals.shape[::2] != (batch, 3) or offsets.shape != normals.shape[:2]:
        raise ValueError(
            f"normals must be ({batch}, K, 3) and offsets ({batch}, K), got {tuple(normals.shape)} and "
            f"{tuple(offsets.shape)}"
        )
    hidden = (points @ normals.mT > offsets[:, None]).any(dim=-1)  # (B, N)
    return _hide(points, labels, hidden, min_visible)


def _check_clouds(points: Tensor, labels: Tensor) -> None:
    if points.ndim != 3 or points.shape[-1] != 3 or labels.shape != points.shape[:2]:
        raise ValueError(
            f"points must be (B, N, 3) and labels (B, N), got {tuple(points.shape)} and {tuple(labels.shape)}"
        )


def _hide(points: Tensor, labels: Tensor, hidden: Tensor, min_visible: int) -> tuple[Tensor, Tensor]:
    """The clouds with their `hidden` (B, N) points replaced by random copies of the visible ones; a cloud
    with fewer than `min_visible` visible points unchanged."""
    if min_visible < 1:
        raise ValueError(f"min_visible must be >= 1, got {min_visible}")
    hidden = hidden & ((~hidden).sum(dim=1) >= min_visible)[:, None]
    visible = (~hidden).to(points.dtype)
    copies = torch.multinomial(visible, points.shape[1], replacement=True)  # (B, N) visible indices
    own = torch.arange(points.shape[1], device=points.device).expand_as(copies)
    return _take(points, labels, torch.where(hidden, copies, own))


def thin_clouds(points: Tensor, labels: Tensor, keep: Tensor) -> tuple[Tensor, Tensor]:
    """Keeps `keep[b]` distinct points of cloud `b`, drawn at random, and fills the rest with copies of them.

    A training-time augmentation: a camera that sees the door in fewer pixels than the cloud has points gives
    that cloud, since the env repeats points to fill it (`gym_door.sensing.farthest_point_sample`). Draws use
    torch's global generator; the points come back in a random order (the PointNet does not see order).

    Args:
        points: (B, N, 3) clouds [m]. labels: (B, N) per-point labels, carried with their points.
        keep: (B,) integers in [1, N]: distinct points per cloud (N keeps all of them).

    Returns:
        (B, N, 3) clouds and (B, N) labels.
    """
    _check_clouds(points, labels)
    batch, num = points.shape[:2]
    if keep.shape != (batch,) or keep.dtype.is_floating_point or not ((keep >= 1) & (keep <= num)).all():
        raise ValueError(f"keep must be ({batch},) integers in [1, {num}], got {keep.tolist()}")
    order = torch.rand(batch, num, device=points.device).argsort(dim=1)  # a random permutation per cloud
    slot = torch.arange(num, device=points.device).expand(batch, num)
    refill = (torch.rand(batch, num, device=points.device) * keep[:, None]).long()  # a kept slot
    index = order.gather(1, torch.where(slot < keep[:, None], slot, refill))
    return _take(points, labels, index)


def _take(points: Tensor, labels: Tensor, index: Tensor) -> tuple[Tensor, Tensor]:
    """The points (B, N, 3) and their labels (B, N) at `index` (B, N) of each cloud."""
    return points.gather(1, index[..., None].expand_as(points)), labels.gather(1, index)
