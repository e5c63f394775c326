"""From a rendered depth image to the observation's point clouds and the contact label (pure numpy)."""

import fpsample
import numpy as np

from gym_door.constants import DEPTH_ENCODING_MAX

FPS_TREE_HEIGHT = 5  # k-d tree height of the bucket FPS (buckets of 32 points; fastest for 2-8k points)
CONTACT_RADIUS = 0.03  # [m] points this close to the grasp point are labelled 1
# Scene-cloud crop in the base frame [m]: everything the robot and any placement of the door can occupy,
# with the floor (z = 0) cut away.
SCENE_BOX_LOW = np.array([-0.4, -1.0, 0.01])
SCENE_BOX_HIGH = np.array([1.4, 1.0, 1.4])


def depth_to_points(
    depth: np.ndarray,
    fovy_deg: float,
    cam_pos: np.ndarray,
    cam_mat: np.ndarray,
    mask: np.ndarray | None = None,
) -> np.ndarray:
    """Deproject a pinhole depth image to points in the base (world) frame.

    Args:
        depth: (H, W) distance along the optical axis [m], row 0 at the top of the image.
        fovy_deg: vertical field of view [deg]; pixels are square (MuJoCo's fixed cameras).
        cam_pos: (3,) camera position; cam_mat: (3, 3) camera-to-world rotation (MuJoCo: looks along -Z,
            +Y up in the image).
        mask: optional (H, W) bool: deproject only these pixels (the env's clouds need the third of the
            image where something is drawn).

    Returns:
        (H * W, 3) float64 points in row-major pixel order; with a mask, those of the masked pixels,
        (mask.sum(), 3), in the same order.
    """
    height, width = depth.shape
    focal = 0.5 * height / np.tan(np.deg2rad(fovy_deg) / 2)
    rows, cols = np.indices(depth.shape).reshape(2, -1) if mask is None else np.nonzero(mask)
    u = cols + 0.5 - width / 2
    v = rows + 0.5 - height / 2
    z = depth[rows, cols].astype(np.float64)
    points_cam = np.stack([u * z / focal, -v * z / focal, -z], axis=-1)
    return points_cam @ np.asarray(cam_mat).T + np.asarray(cam_pos)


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


def in_box(points: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """Boolean mask (N,) of the points (N, 3) inside the axis-aligned box [low, high]."""
    return np.all((points >= low) & (points <= high), axis=1)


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
