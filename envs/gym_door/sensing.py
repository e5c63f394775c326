"""From a depth image to the observation's point clouds and the contact label (numpy; two numba kernels).

One implementation for the simulator and a real camera: the env deprojects its rendered depth with
`deproject` (a MuJoCo camera's intrinsics from `mujoco_intrinsics`), and `cloud_source="crop"` makes the
door cloud with `crop_door_points` (crop box, floor cut, the robot's own points removed by
`gym_door.self_filter`, what lies behind the door's face cut by `gym_door.panel_face`, isolated points
dropped), the same functions the `objectcentric_depth_to_cloud` processor step runs on a real camera's frames.
"""

from collections.abc import Callable
from typing import NamedTuple

import fpsample
import numba
import numpy as np

from gym_door.constants import DEPTH_ENCODING_MAX
from gym_door.panel_face import points_behind_face

FPS_TREE_HEIGHT = 5  # k-d tree height of the bucket FPS (buckets of 32 points; fastest for 2-8k points)
CONTACT_RADIUS = 0.03  # [m] points this close to the grasp point are labelled 1
# Scene-cloud crop in the base frame [m]: everything the robot and any placement of the door can occupy,
# with the floor (z = 0) cut away.
SCENE_BOX_LOW = np.array([-0.4, -1.0, 0.01])
SCENE_BOX_HIGH = np.array([1.4, 1.0, 1.4])
# Door crop box in the base frame [m] (`cloud_source="crop"`): the door panel and handle of every placement,
# door size and placement noise of the knob ranges (`gym_door.variations`), closed to 60 deg open, with >= 3 cm
# to spare (tested); the floor (z = 0) is cut at 3 cm, below the lowest panel edge (4 cm at door_scale 0.8)
# and > 4 sigma of the D435 model's depth error on the floor there (not on the floor 1.6-1.8 m off that a
# camera turned +30 deg sees beside the door: its strays above the cut go as isolated points,
# `ISOLATED_RADIUS`).
CROP_BOX_LOW = np.array([-0.10, -0.80, 0.03])
CROP_BOX_HIGH = np.array([1.05, 0.52, 1.05])
# [m] `crop_behind_face`: points this far behind the door's face (from the camera) are cut. Thicker than the
# thickest panel of the knob ranges (2.4 cm) plus depth noise, thinner than the 5 cm tail that signs the door
# frame's normal (`panel_face.MIN_HANDLE_TAIL`), so what stays behind the face can never flip it.
BEHIND_FACE_DEPTH = 0.04
# [m] `at_or_above` keeps the pixels whose point lies this far below the height too: far above the rounding of
# `deproject` against its per-pixel product (~1e-15 m), far below anything a cloud could see.
_HEIGHT_SLACK = 1e-6
# [m] `crop_isolated_radius`: a crop point with no other point this close is dropped. Depth noise puts a few
# points beyond the fixed margins, 3.6-4.3 sigma of the D435 model towards the camera: off the arm's base
# past the self-filter's 2 cm, off the floor above the 3 cm cut. Alone, 30-60 cm from the door, such a point
# is kept by farthest-point sampling and moves the cloud's box by half that. Wider than the gaps inside the
# door's cloud (a handle bar stands 8 cm out on its posts, the gripper hides parts of it), narrower than the
# base's distance.
ISOLATED_RADIUS = 0.10


CLOUD_SOURCES = ("mask", "crop")  # the `cloud_source` knob: the renderer's segmentation, or as a real robot


def validate_cloud_source(cloud_source: str) -> str:
    """Check the `cloud_source` knob; a ValueError names it and the choices."""
    if cloud_source not in CLOUD_SOURCES:
        raise ValueError(f"cloud_source={cloud_source!r} is unknown; choose one of {CLOUD_SOURCES}.")
    return cloud_source


class Intrinsics(NamedTuple):
    """Pinhole intrinsics [px] of a depth image: pixel (row v, column u) sees the ray
    ((u - cx) / fx, (v - cy) / fy, 1) in the camera's optical frame (OpenCV: x right, y down, z forward),
    integer (u, v) at pixel centres, as RealSense and OpenCV calibrations give them."""

    fx: float
    fy: float
    cx: float
    cy: float


def mujoco_intrinsics(fovy_deg: float, height: int, width: int) -> Intrinsics:
    """Intrinsics of a MuJoCo camera's (height, width) image: square pixels, vertical field of view [deg]."""
    focal = 0.5 * height / np.tan(np.deg2rad(fovy_deg) / 2)
    return Intrinsics(focal, focal, width / 2 - 0.5, height / 2 - 0.5)


def optical_rotation(cam_mat: np.ndarray) -> np.ndarray:
    """Optical-frame-to-world rotation (3, 3) of a MuJoCo camera whose camera-to-world rotation is `cam_mat`
    (MuJoCo cameras look along -Z with +Y up; the optical frame looks along +Z with +Y down)."""
    return np.asarray(cam_mat) * np.array([1.0, -1.0, -1.0])


def deproject(
    depth: np.ndarray,
    intrinsics: Intrinsics,
    cam_pos: np.ndarray,
    cam_rot: np.ndarray,
    mask: np.ndarray | None = None,
) -> np.ndarray:
    """Deproject a pinhole depth image to points in the base (world) frame.

    Args:
        depth: (H, W) distance along the optical axis [m], row 0 at the top of the image.
        intrinsics: the image's pinhole intrinsics [px].
        cam_pos: (3,) camera position [m]; cam_rot: (3, 3) optical-frame-to-base rotation (`Intrinsics`).
        mask: optional (H, W) bool: deproject only these pixels.

    Returns:
        (H * W, 3) float64 points in row-major pixel order; with a mask, those of the masked pixels,
        (mask.sum(), 3), in the same order.
    """
    rows, cols = np.indices(depth.shape).reshape(2, -1) if mask is None else np.nonzero(mask)
    z = depth[rows, cols].astype(np.float64)
    x = (cols - intrinsics.cx) * z / intrinsics.fx
    y = (rows - intrinsics.cy) * z / intrinsics.fy
    return np.stack([x, y, z], axis=-1) @ np.asarray(cam_rot).T + np.asarray(cam_pos)


def at_or_above(
    depth: np.ndarray, intrinsics: Intrinsics, cam_pos: np.ndarray, cam_rot: np.ndarray, height: float
) -> np.ndarray:
    """(H, W) bool: the pixels whose deprojected point (`deproject`, same arguments) lies at or above `height`
    [m] in the base frame, or within `_HEIGHT_SLACK` below it (the rounding of `deproject`'s matrix product
    against this per-pixel product, ~1e-15 m). A crop with depth noise deprojects the floor; none of its
    points below the crop box's floor can enter a cloud, so they need no deprojection."""
    rows, cols = _ray_columns(intrinsics, depth.shape)
    rot = np.asarray(cam_rot)
    # Base-frame z of a pixel's point per metre of depth (the optical frame's ray (a, b, 1) rotated).
    rise = rot[2, 0] * cols + rot[2, 1] * rows + rot[2, 2]
    return depth * rise >= height - cam_pos[2] - _HEIGHT_SLACK


def _ray_columns(intrinsics: Intrinsics, shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """The optical rays' (a, b) of an image of `shape` (H, W): b (H, 1), a (W,), as `deproject` makes them."""
    return ((np.arange(shape[0]) - intrinsics.cy) / intrinsics.fy)[:, None], (
        np.arange(shape[1]) - intrinsics.cx
    ) / intrinsics.fx


def depth_to_points(
    depth: np.ndarray,
    fovy_deg: float,
    cam_pos: np.ndarray,
    cam_mat: np.ndarray,
    mask: np.ndarray | None = None,
) -> np.ndarray:
    """`deproject` for a MuJoCo camera: vertical field of view [deg], square pixels, `cam_mat` (3, 3) its
    camera-to-world rotation (looks along -Z, +Y up in the image); other arguments and result as `deproject`."""
    intrinsics = mujoco_intrinsics(fovy_deg, *depth.shape)
    return deproject(depth, intrinsics, cam_pos, optical_rotation(cam_mat), mask=mask)


def in_image(
    point: np.ndarray, fovy_deg: float, cam_pos: np.ndarray, cam_mat: np.ndarray, height: int, width: int
) -> bool:
    """Whether the world point (3,) projects into the (height, width) image of the camera: in front of it and
    inside its frustum (the inverse of `depth_to_points`, same arguments)."""
    x, y, z = (np.asarray(point, dtype=np.float64) - cam_pos) @ np.asarray(cam_mat)  # camera frame
    if z >= 0.0:  # the camera looks along -Z
        return False
    focal = 0.5 * height / np.tan(np.deg2rad(fovy_deg) / 2)
    return abs(focal * x / -z) <= width / 2 and abs(focal * y / -z) <= height / 2


def validate_box(
    low: tuple[float, float, float], high: tuple[float, float, float]
) -> tuple[np.ndarray, np.ndarray]:
    """Check a crop box's corners [m] (3 finite values each, low < high per axis); a ValueError names the knob."""
    corners = []
    for name, corner in (("crop_box_low", low), ("crop_box_high", high)):
        array = np.asarray(corner, dtype=np.float64)
        if array.shape != (3,) or not np.all(np.isfinite(array)):
            raise ValueError(f"{name}={corner!r} must be 3 finite coordinates [m] in the base frame.")
        corners.append(array)
    if not np.all(corners[0] < corners[1]):
        low, high = (tuple(corner.tolist()) for corner in corners)
        raise ValueError(f"crop_box_low={low} must be below crop_box_high={high} on every axis.")
    return corners[0], corners[1]


def in_box(points: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """Boolean mask (N,) of the points (N, 3) inside the axis-aligned box [low, high]."""
    x, y, z = np.asarray(points).T  # per coordinate: ~6x faster than a reduction over the last axis
    return (x >= low[0]) & (x <= high[0]) & (y >= low[1]) & (y <= high[1]) & (z >= low[2]) & (z <= high[2])


def points_in_box(points: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """`points[in_box(points, low, high)]` (N, 3) -> (M, 3), same dtype and order, in one compiled pass
    (`_points_in_box`): the crop's first cut of every deprojected pixel, the floor's too (~4 x faster)."""
    points = np.ascontiguousarray(points).reshape(-1, 3)
    return _points_in_box(points, np.asarray(low, dtype=np.float64), np.asarray(high, dtype=np.float64))


@numba.njit(cache=True)
def _points_in_box(points, low, high):
    """`points_in_box`: each point's coordinates compared with the box's as `in_box` does, then the points
    inside copied in order."""
    inside = np.empty(len(points), dtype=np.bool_)
    count = 0
    for i in range(len(points)):
        x, y, z = points[i, 0], points[i, 1], points[i, 2]
        inside[i] = low[0] <= x <= high[0] and low[1] <= y <= high[1] and low[2] <= z <= high[2]
        count += inside[i]
    kept = np.empty((count, 3), dtype=points.dtype)
    row = 0
    for i in range(len(points)):
        if inside[i]:
            kept[row, 0], kept[row, 1], kept[row, 2] = points[i, 0], points[i, 1], points[i, 2]
            row += 1
    return kept


def validate_behind_face(depth: float | None) -> float | None:
    """`crop_behind_face` checked: > 0 [m], or None (no cut)."""
    if depth is not None and not (np.isfinite(depth) and depth > 0):
        raise ValueError(
            f"crop_behind_face={depth!r} must be > 0 [m], or None to keep what lies behind the door."
        )
    return depth


def validate_isolated_radius(radius: float | None) -> float | None:
    """`crop_isolated_radius` checked: > 0 [m], or None (keep isolated points)."""
    if radius is not None and not (np.isfinite(radius) and radius > 0):
        raise ValueError(f"crop_isolated_radius={radius!r} must be > 0 [m], or None to keep isolated points.")
    return radius


def isolated_points(points: np.ndarray, radius: float) -> np.ndarray:
    """Which points (N, 3) have no other point closer than `radius` [m]: (N,) bool (none of fewer than 2 points).

    A surface seen by a camera gives points about a pixel apart; a depth sample alone in a ball that wide is a
    stray one (a noise tail past a margin), not an object. Two points in one cube of side radius / 2 are closer
    than the radius (at most 0.87 of it), so only the points alone in their cube are compared with the others:
    a handful per frame, where a k-d tree over all of them cost ~1.5 ms a step (`_isolated`, compiled).
    """
    points = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
    return _isolated(points, float(radius))


@numba.njit(cache=True)
def _isolated(points, radius):
    """`isolated_points`: the points per cube of side radius / 2 counted in a hash table of the occupied cubes
    (open addressing, at least twice as many slots as points), then each point alone in its cube compared with
    every other point until one is closer than `radius`."""
    count = len(points)
    isolated = np.zeros(count, dtype=np.bool_)
    if count < 2:
        return isolated
    slots = 2
    while slots < 2 * count:
        slots *= 2
    cube = np.empty((slots, 3), dtype=np.int64)  # the cube in each used slot
    per_slot = np.zeros(slots, dtype=np.int64)  # its points
    slot_of = np.empty(count, dtype=np.int64)
    side = 0.5 * radius
    for i in range(count):
        x = np.int64(np.floor(points[i, 0] / side))
        y = np.int64(np.floor(points[i, 1] / side))
        z = np.int64(np.floor(points[i, 2] / side))
        slot = ((x * 73856093) ^ (y * 19349663) ^ (z * 83492791)) & (slots - 1)
        while per_slot[slot] > 0 and not (cube[slot, 0] == x and cube[slot, 1] == y and cube[slot, 2] == z):
            slot = (slot + 1) & (slots - 1)
        cube[slot, 0], cube[slot, 1], cube[slot, 2] = x, y, z
        per_slot[slot] += 1
        slot_of[i] = slot
    limit = radius**2
    for i in range(count):
        if per_slot[slot_of[i]] != 1:
            continue
        isolated[i] = True
        for j in range(count):
            if j != i:
                dx, dy, dz = (
                    points[i, 0] - points[j, 0],
                    points[i, 1] - points[j, 1],
                    points[i, 2] - points[j, 2],
                )
                if dx * dx + dy * dy + dz * dz < limit:
                    isolated[i] = False
                    break
    return isolated


def crop_door_points(
    points: np.ndarray,
    box_low: np.ndarray,
    box_high: np.ndarray,
    is_robot: Callable[[np.ndarray], np.ndarray],
    camera_position: np.ndarray,
    behind_face: float | None = BEHIND_FACE_DEPTH,
    isolated_radius: float | None = ISOLATED_RADIUS,
) -> np.ndarray:
    """The door cloud of `cloud_source="crop"` before sampling: the points (N, 3) [m, base frame] inside the crop
    box [box_low, box_high] (whose floor is its low z) that `is_robot` (a placed `SelfFilter.contains`) does
    not claim, less those more than `behind_face` [m] behind the door's face as seen from `camera_position`
    (3,) (`panel_face.points_behind_face`: the door frame behind an opened panel; None keeps them), less those
    with no other point within `isolated_radius` [m] (`isolated_points`: stray depth samples; None keeps
    them). Whatever else is in the box (the door frame in the panel's plane) stays."""
    points = points_in_box(points, box_low, box_high)
    points = points[~is_robot(points)]
    if behind_face is not None:
        points = points[~points_behind_face(points, camera_position, behind_face)]
    if isolated_radius is not None:
        points = points[~isolated_points(points, isolated_radius)]
    return points


def door_points_from_depth(
    depth: np.ndarray,
    intrinsics: Intrinsics,
    cam_pos: np.ndarray,
    cam_rot: np.ndarray,
    box_low: np.ndarray,
    box_high: np.ndarray,
    is_robot: Callable[[np.ndarray], np.ndarray],
    behind_face: float | None = BEHIND_FACE_DEPTH,
    isolated_radius: float | None = ISOLATED_RADIUS,
) -> np.ndarray:
    """`crop_door_points` of a depth image's valid pixels (depth > 0, a camera's holes are 0); arguments as
    `deproject`. Returns (M, 3) float64 [m] in the base frame."""
    valid = np.isfinite(depth) & (depth > 0)
    return crop_door_points(
        deproject(depth, intrinsics, cam_pos, cam_rot, mask=valid),
        box_low,
        box_high,
        is_robot,
        cam_pos,
        behind_face,
        isolated_radius,
    )


def farthest_point_sample(points: np.ndarray, num_points: int, rng: np.random.Generator) -> np.ndarray:
    """Downsample to exactly `num_points` points by farthest-point sampling.

    `fpsample`'s bucket-based FPS (QuickFPS, a k-d tree of buckets) picks a near-identical set at a
    third of the cost of Open3D's exact FPS, which was half of a `clouds` env step. It starts from the
    first point, so it is deterministic. With fewer input points than asked for, all of them are kept and
    the rest are drawn again with replacement from `rng` (the env's generator). With no input point at all
    the cloud is all zeros.

    Returns:
        (num_points, 3) float32.
    """
    if len(points) == 0:
        return np.zeros((num_points, 3), dtype=np.float32)
    if len(points) <= num_points:
        extra = rng.integers(0, len(points), size=num_points - len(points))
        return np.concatenate([points, points[extra]]).astype(np.float32)
    # The tree cannot have more leaves than points (a cloud of a few points, e.g. a door seen edge-on).
    height = min(FPS_TREE_HEIGHT, int(np.log2(len(points))))
    index = fpsample.bucket_fps_kdline_sampling(points, num_points, h=height, start_idx=0)
    return points[index].astype(np.float32)


def contact_label(points: np.ndarray, grasp_point: np.ndarray, radius: float = CONTACT_RADIUS) -> np.ndarray:
    """1 for the points within `radius` [m] of the grasp point, else 0; never all zero.

    If no point is that close, the single nearest point is labelled 1.

    Args:
        points: (N, 3) door cloud, base frame. grasp_point: (3,) base frame.

    Returns:
        (N,) float32 in {0, 1}.
    """
    distance = np.linalg.norm(points - np.asarray(grasp_point), axis=1)
    label = (distance <= radius).astype(np.float32)
    if not label.any():
        label[np.argmin(distance)] = 1.0
    return label


def encode_depth(depth: np.ndarray) -> np.ndarray:
    """Depth [m] (H, W) -> uint8 (H, W, 3): round(255 * clip(depth / 2 m, 0, 1)) on all three channels."""
    scaled = np.rint(255.0 * np.clip(depth / DEPTH_ENCODING_MAX, 0.0, 1.0)).astype(np.uint8)
    return np.repeat(scaled[..., None], 3, axis=-1)
