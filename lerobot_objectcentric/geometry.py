"""Pure geometry of the object-centric representation (paper section 3.1, pose estimation of section 3.3).

Conventions (shared with `gym_door.rotations`):
- rot6d = the first two COLUMNS of a rotation matrix, `[R[:, 0], R[:, 1]]`, back by Gram-Schmidt
  (Zhou et al. 2019).
- Pose vector (10,) = `[x, y, z, rot6d (6), gripper_width]` in [m].
- `R_door` (3, 3) has the door axes X, Y, Z as columns in the base frame (door-to-base); the paper's
  world-to-door rotation `^A_C R` is `R = R_door.T`, and that `R` is what the contact-frame functions take.
"""

from collections.abc import Callable

import numpy as np
import torch
import torch.nn.functional as F
from torch import Tensor

from gym_door.panel_face import panel_normal

POSE_DIM = 10
# Fewest points for which a bounding box of a door cloud means anything.
MIN_DOOR_POINTS = 10
# Lowest height [m] of a cloud that counts as a door to scale (a door seen at all is 0.5 m or taller).
MIN_DOOR_HEIGHT = 0.05
# What `normalize_cloud` centres a cloud on (see `cloud_centers`).
CLOUD_CENTERS = ("box", "centroid")
_WORLD_UP = np.array([0.0, 0.0, 1.0])


def matrix_to_rot6d(matrix: Tensor) -> Tensor:
    """Rotation matrices to the 6-D representation (first two columns).

    Args:
        matrix: (..., 3, 3) rotation matrices.

    Returns:
        (..., 6) `[R[..., :, 0], R[..., :, 1]]`.
    """
    if matrix.shape[-2:] != (3, 3):
        raise ValueError(f"matrix_to_rot6d expects (..., 3, 3), got shape {tuple(matrix.shape)}")
    return torch.cat([matrix[..., :, 0], matrix[..., :, 1]], dim=-1)


def rot6d_to_matrix(rot6d: Tensor) -> Tensor:
    """6-D representation to rotation matrices by Gram-Schmidt (Zhou et al. 2019).

    Works on any (not necessarily orthonormal) network output, so it is also how poses are
    re-orthonormalised.

    Args:
        rot6d: (..., 6) two 3-vectors, the first two columns before orthonormalisation.

    Returns:
        (..., 3, 3) rotation matrices with det +1.
    """
    if rot6d.shape[-1] != 6:
        raise ValueError(f"rot6d_to_matrix expects (..., 6), got shape {tuple(rot6d.shape)}")
    b1 = F.normalize(rot6d[..., :3], dim=-1)
    a2 = rot6d[..., 3:]
    b2 = F.normalize(a2 - (b1 * a2).sum(dim=-1, keepdim=True) * b1, dim=-1)
    b3 = torch.linalg.cross(b1, b2, dim=-1)
    return torch.stack([b1, b2, b3], dim=-1)


def _check_frame_args(pose: Tensor, rotation: Tensor, contact_point: Tensor) -> None:
    if pose.ndim not in (2, 3) or pose.shape[-1] != POSE_DIM:
        raise ValueError(f"pose must be (B, {POSE_DIM}) or (B, T, {POSE_DIM}), got {tuple(pose.shape)}")
    batch = pose.shape[0]
    if rotation.shape != (batch, 3, 3):
        raise ValueError(f"rotation must be ({batch}, 3, 3) to match the pose, got {tuple(rotation.shape)}")
    if contact_point.shape != (batch, 3):
        raise ValueError(
            f"contact_point must be ({batch}, 3) to match the pose, got {tuple(contact_point.shape)}"
        )


def _transform_pose(pose: Tensor, rotation: Tensor, offset_before: Tensor, offset_after: Tensor) -> Tensor:
    """`p' = rotation (p - offset_before) + offset_after`, `R_ee' = rotation R_ee`, `w' = w`."""
    if pose.ndim == 3:  # (B, T, 10): one frame per sample, shared by its chunk
        rotation = rotation.unsqueeze(1)  # (B, 1, 3, 3)
        offset_before = offset_before.unsqueeze(1)  # (B, 1, 3)
        offset_after = offset_after.unsqueeze(1)
    position = (rotation @ (pose[..., :3] - offset_before).unsqueeze(-1)).squeeze(-1) + offset_after
    ee_rotation = rotation @ rot6d_to_matrix(pose[..., 3:9])
    return torch.cat([position, matrix_to_rot6d(ee_rotation), pose[..., 9:]], dim=-1)


def pose_to_contact_frame(pose: Tensor, rotation: Tensor, contact_point: Tensor) -> Tensor:
    """Base-frame poses into the contact frame A_t = (R, p*).

    Follows section 3.1 "Actuation" without its `+ T` term (DESIGN.md "Reading the paper's equations":
    only without it is the forward map the inverse of the inference equation of section 3.2):
    `p^A = R (p - p*)`, `R_ee^A = R R_ee`, `w^A = w`.

    Args:
        pose: (B, 10) or (B, T, 10) poses `[p (3), rot6d (6), w]` in the base frame [m].
        rotation: (B, 3, 3) world-to-door rotation `R = R_door^T`.
        contact_point: (B, 3) contact point p* in the base frame [m].

    Returns:
        Poses in A_t, same shape as `pose`; the rot6d part is re-orthonormalised.
    """
    _check_frame_args(pose, rotation, contact_point)
    return _transform_pose(pose, rotation, contact_point, torch.zeros_like(contact_point))


def pose_from_contact_frame(pose: Tensor, rotation: Tensor, contact_point: Tensor) -> Tensor:
    """Contact-frame poses back to the base frame, the inverse of `pose_to_contact_frame`.

    Section 3.2 "Inference": `p = R^T p^A + p*`, `R_ee = R^T R_ee^A`, `w = w^A`.

    Args:
        pose: (B, 10) or (B, T, 10) poses in A_t.
        rotation: (B, 3, 3) world-to-door rotation R of the frame the poses are expressed in.
        contact_point: (B, 3) contact point p* in the base frame [m].

    Returns:
        Base-frame poses, same shape as `pose`; the rot6d part is re-orthonormalised.
    """
    _check_frame_args(pose, rotation, contact_point)
    return _transform_pose(pose, rotation.transpose(-1, -2), torch.zeros_like(contact_point), contact_point)


def cloud_centers(points: Tensor, rotation: Tensor, center: str) -> Tensor:
    """The centres (B, 3), base frame, that `normalize_cloud` moves to the origin.

    "centroid" is the paper's: the mean of the points, which follows where the camera's pixels fall on the door
    (their density is uneven: far and turned-away parts of the panel get fewer). "box" is the middle of the
    cloud's extent along each door axis, the centre of its oriented bounding box, and depends only on the
    door's edges. On expert-driven episodes (4 per setting, every 5th frame) the labelled p* relative to the
    centroid lay 8-12 cm (along Z) from where it lies at the training placement for a door turned -30 deg at
    y > 0 and for side and high cameras; relative to the box centre, 0.7-2.1 cm.

    Args:
        points: (B, N, 3) clouds in the base frame [m].
        rotation: (B, 3, 3) world-to-door rotation R.
        center: One of `CLOUD_CENTERS`.
    """
    if center not in CLOUD_CENTERS:
        raise ValueError(f"center must be one of {CLOUD_CENTERS}, got {center!r}")
    if center == "centroid":
        return points.mean(dim=1)
    aligned = points @ rotation.transpose(-1, -2)
    middle = (aligned.amax(dim=1) + aligned.amin(dim=1)) / 2
    return (middle.unsqueeze(1) @ rotation).squeeze(1)  # back to the base frame: p = p' R


def normalize_cloud(points: Tensor, rotation: Tensor, center: str) -> Tensor:
    """Aligns clouds with the door frame about their centre (section 3.1 "Perception").

    `P' = R (P - c)` with c from `cloud_centers` (the paper's equation, with c its centroid, without its
    `+ T`; see `pose_to_contact_frame`).

    Args:
        points: (B, N, 3) clouds in the base frame [m].
        rotation: (B, 3, 3) world-to-door rotation R.
        center: One of `CLOUD_CENTERS`.

    Returns:
        (B, N, 3) normalised clouds.
    """
    if points.ndim != 3 or points.shape[-1] != 3:
        raise ValueError(f"points must be (B, N, 3), got {tuple(points.shape)}")
    if rotation.shape != (points.shape[0], 3, 3):
        raise ValueError(f"rotation must be ({points.shape[0]}, 3, 3), got {tuple(rotation.shape)}")
    centred = points - cloud_centers(points, rotation, center).unsqueeze(1)
    return centred @ rotation.transpose(-1, -2)


def to_cloud_frame(x: Tensor, anchor: Tensor, anchor_normalized: Tensor, rotation: Tensor) -> Tensor:
    """Base-frame points x (B, M, 3) in the frame of a cloud normalised by `normalize_cloud`.

    P' = (P - c) R^T is affine, so x' = a' + (x - a) R^T for any point a of the cloud known in both frames
    (`anchor`, `anchor_normalized`: (B, 1, 3), or (B, M, 3) one per point of x), whatever the centre c.
    """
    return anchor_normalized + (x - anchor) @ rotation.transpose(-1, -2)


def from_cloud_frame(
    x_normalized: Tensor, anchor: Tensor, anchor_normalized: Tensor, rotation: Tensor
) -> Tensor:
    """The inverse of `to_cloud_frame`: points of the normalised frame (B, M, 3) in the base frame,
    x = a + (x' - a') R."""
    return anchor + (x_normalized - anchor_normalized) @ rotation


def door_extents(normalized: Tensor) -> Tensor:
    """Extents (B, 3) [m] of door clouds aligned by `normalize_cloud` along the door's X, Y (width) and Z
    (height, along the hinge) axes.

    In the training views the whole panel is in view, and its extents do not change as the handle and the arm
    hide parts of it (expert episodes at four placements, with the default and a side camera: 0.789-0.800 m at
    `door_scale=1`, 0.960 m at 1.2; the width 0.453-0.455 m). A camera close to the door or looking past it cuts
    the panel off at the image's edge (`height_factors`, `cut_extents`).
    """
    if normalized.ndim != 3 or normalized.shape[-1] != 3:
        raise ValueError(f"normalized must be (B, N, 3), got {tuple(normalized.shape)}")
    return normalized.amax(dim=1) - normalized.amin(dim=1)


def door_heights(normalized: Tensor) -> Tensor:
    """Heights (B,) of aligned door clouds: their extent along the hinge (`door_extents`)."""
    return door_extents(normalized)[:, 2]


def height_factors(normalized: Tensor, height: Tensor | float, width: Tensor | float | None = None) -> Tensor:
    """Factors (B,) that bring aligned door clouds to the training doors' size: to `height` [m], or with `width`
    [m] the smaller of height / h and width / w; 1 for clouds flatter than `MIN_DOOR_HEIGHT` (no door in view).

    A door is scaled as a whole, and the image's edge and the arm only ever shorten its width and height, so the
    extent cut least measures its size: a camera close to the door or looking past it cuts the panel's top or
    side off, and from the height alone a door with 0.67 m of its 0.8 m in view read as 1.2x too small.
    """
    extents = door_extents(normalized)
    heights = extents[:, 2]
    factors = _like(height, heights) / heights.clamp_min(MIN_DOOR_HEIGHT)
    if width is not None:
        factors = torch.minimum(factors, _like(width, heights) / extents[:, 1].clamp_min(MIN_DOOR_HEIGHT))
    return torch.where(heights > MIN_DOOR_HEIGHT, factors, 1.0)


def cut_extents(normalized: Tensor, factors: Tensor, height: Tensor | float, width: Tensor | float) -> Tensor:
    """Half of what aligned door clouds (B, N, 3), scaled by `factors` (B,) (`height_factors`), lack of the
    training doors' width and height: (B, 3) [m], (0, (width - w) / 2, (height - h) / 2), at least 0.

    A cloud cut by the image's edge has its box centre moved by up to this much along each axis, towards the
    end in view; which end was cut the cloud does not say.
    """
    extents = door_extents(normalized) * factors[:, None]
    whole = torch.stack([_like(v, extents) for v in (0.0, width, height)])
    return ((whole - extents) / 2).clamp_min(0.0)


def masked_extents(points: Tensor, mask: Tensor) -> tuple[Tensor, Tensor]:
    """Smallest and largest coordinates (B, 3) of each cloud's points (B, N, 3) where `mask` (B, N) is True;
    +inf and -inf for a cloud with none."""
    if points.ndim != 3 or points.shape[-1] != 3 or mask.shape != points.shape[:2]:
        raise ValueError(
            f"points must be (B, N, 3) and mask (B, N), got {tuple(points.shape)} and {tuple(mask.shape)}"
        )
    inf = _like(torch.inf, points)
    low = torch.where(mask.unsqueeze(-1), points, inf).amin(dim=1)
    high = torch.where(mask.unsqueeze(-1), points, -inf).amax(dim=1)
    return low, high


def clamp_to_centre_bounds(value: Tensor, low: Tensor, high: Tensor, half_length: Tensor | float) -> Tensor:
    """`value` moved to the nearest point that can be the centre of a segment `half_length` long either way
    that covers [`low`, `high`] (elementwise): [high - half_length, low + half_length].

    A part of an object in view bounds where its centre lies. When the seen part is longer than the segment
    the two bounds swap, and the result lies between them. Clamping onto an interval that holds the true
    centre never moves an estimate away from it.
    """
    first, second = high - half_length, low + half_length
    return torch.minimum(torch.maximum(value, torch.minimum(first, second)), torch.maximum(first, second))


def scale_to_height(
    normalized: Tensor, height: Tensor | float, width: Tensor | float | None = None
) -> Tensor:
    """Scales aligned door clouds (B, N, 3) about their centre (the origin) to the training doors' size
    (`height_factors`); clouds flatter than `MIN_DOOR_HEIGHT` (no door in view) are returned unchanged."""
    return normalized * height_factors(normalized, height, width)[:, None, None]


def _like(value: Tensor | float, tensor: Tensor) -> Tensor:
    return torch.as_tensor(value, dtype=tensor.dtype, device=tensor.device)


def _validate_door_cloud(points: np.ndarray) -> np.ndarray:
    points = np.asarray(points, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 3:
        raise ValueError(f"door cloud must be (N, 3), got shape {points.shape}")
    if points.shape[0] == 0:
        raise ValueError("door cloud is empty: no points to fit a bounding box to")
    if points.shape[0] < MIN_DOOR_POINTS:
        raise ValueError(f"door cloud has {points.shape[0]} points, at least {MIN_DOOR_POINTS} are needed")
    if not np.isfinite(points).all():
        raise ValueError(f"door cloud contains NaN or inf ({int((~np.isfinite(points)).sum())} values)")
    singular = np.linalg.svd(points - points.mean(axis=0), compute_uv=False)
    if singular[1] <= 1e-6 * max(singular[0], 1e-12):
        raise ValueError(
            "door cloud is degenerate (collinear or all points coincide): "
            f"singular values {np.array2string(singular, precision=3)}"
        )
    return points


def door_rotation_from_points(points: np.ndarray) -> np.ndarray:
    """Door frame `R_door` (columns X, Y, Z in the base frame) from the door cloud.

    Section 3.3 fits an oriented bounding box (OBB) to the door cloud with Open3D and turns its axes into
    the frame of section 3.1. The box here is the one with a vertical axis whose short horizontal side is
    normal to the panel face. Axis rule (deterministic, equivariant under rigid motions about the
    vertical: moving the whole scene moves the frame by the same motion):

    - Z (hinge axis) = world up +Z. A door's hinge is vertical; fitting it from a partial cloud only adds
      noise.
    - X (normal of the face carrying the handle), horizontal: the normal of the panel's footprint on the
      floor plane (principal axis, refined on the densest 1 cm slab until it converges onto the panel
      face). Signed so that X points from the bulk of the points (the panel, median along X) to the far
      tail (the handle bar sticking out 8-10 cm): the centre of the box lies on the +X side of the
      median. With the handle out of view (no point 3 cm beyond the panel) X points towards the robot's
      base at the origin, the side the handle is on in every placement of the task.
    - Y = Z x X. Deviation: the paper writes `Y = X x Z`, which with columns (X, Y, Z) is left-handed
      (det -1); `Y = Z x X` keeps `R_door` in SO(3).

    Why not Open3D's boxes: on synthetic doors (panel + handle, 1024 FPS points) the PCA-based
    `get_oriented_bounding_box` follows the convex hull's vertices, so the handle and near-square panels
    tilt or swap its axes (mean error 6 deg, worst 44 deg); `get_minimal_oriented_bounding_box` is exact
    when it works but silently returns a zero-extent box for about 1 cloud in 30 with exactly coplanar
    faces, and any extreme-point box tilts by atan(thickness / width) when only the front face and one
    edge of the panel are seen. Fitting the face itself has none of these failures.

    Args:
        points: (N, 3) door cloud (panel + handle) in the base frame [m], N >= 10.

    Returns:
        (3, 3) float64 `R_door` with det +1; the world-to-door rotation of the paper is its transpose.

    Raises:
        ValueError: for a wrong shape, an empty or too small cloud, NaN/inf, or a collinear cloud.
    """
    points = _validate_door_cloud(points)
    normal = panel_normal(points[:, :2])
    x_axis = np.array([normal[0], normal[1], 0.0])
    y_axis = np.cross(_WORLD_UP, x_axis)
    return np.stack([x_axis, y_axis, _WORLD_UP], axis=1)


def door_rotations(points: Tensor) -> Tensor:
    """World-to-door rotations `R = R_door^T` for a batch of door clouds.

    Loops over the batch with `door_rotation_from_points` (about 1 ms per cloud), fine for B <= 64.

    Args:
        points: (B, N, 3) door clouds in the base frame [m].

    Returns:
        (B, 3, 3) float32 world-to-door rotations on the device of `points`.
    """
    return batched_rotations(points, door_rotation_from_points)


def batched_rotations(points: Tensor, frame_rule: Callable[[np.ndarray], np.ndarray]) -> Tensor:
    """World-to-frame rotations `R = R_frame^T` (B, 3, 3) float32, on the device of `points` (B, N, 3):
    `frame_rule` (a cloud (N, 3) -> its frame's rotation (3, 3)) applied to each cloud in float64."""
    if points.ndim != 3 or points.shape[-1] != 3:
        raise ValueError(f"points must be (B, N, 3), got {tuple(points.shape)}")
    if points.shape[0] == 0:
        raise ValueError("points is an empty batch (B = 0)")
    clouds = points.detach().to(device="cpu", dtype=torch.float64).numpy()
    rotations = np.stack([frame_rule(cloud).T for cloud in clouds])
    return torch.from_numpy(rotations).to(device=points.device, dtype=torch.float32)
