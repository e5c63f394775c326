"""Pure projection and drawing: the policy's 3-D quantities drawn over the camera image.

The projection inverts `gym_door.sensing.depth_to_points`, the deprojection the point clouds are made with:
a pinhole with square pixels, focal length `f = H / (2 tan(fovy / 2))` [px], MuJoCo's camera frame (looks
along -Z, +Y up in the image, row 0 at the top), and pixel (row, col) centred on the image-plane point
`(col + 0.5 - W / 2, row + 0.5 - H / 2)`. Pixel coordinates here are (col, row) with integer values at
pixel centres, as OpenCV draws them.
"""

from dataclasses import dataclass

import cv2
import matplotlib
import mujoco
import numpy as np

CONTACT_COLORMAP = "plasma"  # contact probability 0 (dark blue) -> 1 (yellow)
AXIS_COLOURS = ((230, 40, 40), (40, 200, 40), (50, 90, 255))  # door X, Y, Z: red, green, blue (RGB)
CHUNK_COLOUR = (0, 230, 230)  # cyan
CONTACT_POINT_COLOUR = (255, 40, 200)  # magenta
AXIS_LENGTH = 0.12  # [m] drawn length of the door frame's axes


@dataclass(frozen=True)
class Camera:
    """A fixed pinhole camera in the base (world) frame.

    Attributes:
        fovy_deg: Vertical field of view [deg].
        position: (3,) camera position [m].
        rotation: (3, 3) camera-to-world rotation (columns: camera X right, Y up, Z backwards).
    """

    fovy_deg: float
    position: np.ndarray
    rotation: np.ndarray

    @classmethod
    def from_mujoco(cls, model: mujoco.MjModel, data: mujoco.MjData, name: str) -> "Camera":
        """The camera `name` as the env renders it (`data` must be forwarded: `cam_xpos`/`cam_xmat` set)."""
        cam = model.camera(name).id
        return cls(
            float(model.cam_fovy[cam]), data.cam_xpos[cam].copy(), data.cam_xmat[cam].reshape(3, 3).copy()
        )


def project_points(
    points: np.ndarray, camera: Camera, height: int, width: int
) -> tuple[np.ndarray, np.ndarray]:
    """Project base-frame points into an image of `height` x `width` pixels.

    Args:
        points: (N, 3) points [m].

    Returns:
        uv: (N, 2) float (col, row) pixel coordinates (NaN for points at or behind the camera).
        depth: (N,) distance along the optical axis [m] (<= 0 behind the camera).
    """
    local = (np.asarray(points, dtype=np.float64).reshape(-1, 3) - camera.position) @ camera.rotation
    depth = -local[:, 2]
    focal = 0.5 * height / np.tan(np.deg2rad(camera.fovy_deg) / 2)
    safe = np.where(depth > 1e-9, depth, np.nan)
    col = local[:, 0] * focal / safe + width / 2 - 0.5
    row = -local[:, 1] * focal / safe + height / 2 - 0.5
    return np.stack([col, row], axis=-1), depth


def contact_colours(values: np.ndarray) -> np.ndarray:
    """(N,) contact probabilities or labels in [0, 1] -> (N, 3) uint8 RGB colours of `CONTACT_COLORMAP`."""
    rgba = matplotlib.colormaps[CONTACT_COLORMAP](np.clip(np.asarray(values, dtype=np.float64), 0.0, 1.0))
    return (255 * rgba[:, :3]).astype(np.uint8)


def _pixel(uv: np.ndarray) -> tuple[int, int]:
    return round(float(uv[0])), round(float(uv[1]))


def draw_points(image: np.ndarray, uv: np.ndarray, colours: np.ndarray, radius: int = 2) -> None:
    """Draw filled dots in place, in the order given (later ones cover earlier ones)."""
    for i in np.flatnonzero(np.isfinite(uv).all(axis=1)):
        cv2.circle(image, _pixel(uv[i]), radius, tuple(int(c) for c in colours[i]), -1, cv2.LINE_AA)


def draw_polyline(
    image: np.ndarray, uv: np.ndarray, colour: tuple[int, int, int], thickness: int = 2
) -> None:
    """Draw the path through `uv` (N, 2) in place, with a dot at every vertex; non-finite vertices split it."""
    finite = np.isfinite(uv).all(axis=1)
    for i in range(len(uv) - 1):
        if finite[i] and finite[i + 1]:
            cv2.line(image, _pixel(uv[i]), _pixel(uv[i + 1]), colour, thickness, cv2.LINE_AA)
    for i in np.flatnonzero(finite):
        cv2.circle(image, _pixel(uv[i]), thickness, colour, -1, cv2.LINE_AA)


def draw_frame(
    image: np.ndarray, camera: Camera, origin: np.ndarray, rotation: np.ndarray, length: float = AXIS_LENGTH
) -> None:
    """Draw a frame's axes in place: `rotation` (3, 3) world-to-frame (rows = the frame's axes in the base
    frame, like `observation.door_rotation`), from `origin` (3,) [m], X red, Y green, Z blue."""
    ends = np.asarray(origin) + length * np.asarray(rotation)
    uv, _ = project_points(np.vstack([origin, ends]), camera, *image.shape[:2])
    if not np.isfinite(uv).all():
        return
    for axis in range(3):
        cv2.arrowedLine(
            image, _pixel(uv[0]), _pixel(uv[axis + 1]), AXIS_COLOURS[axis], 2, cv2.LINE_AA, tipLength=0.2
        )


def draw_marker(image: np.ndarray, uv: np.ndarray, colour: tuple[int, int, int], size: int = 7) -> None:
    """Draw a ring of radius `size` [px] at `uv` (2,) in place (the contact point p*)."""
    if np.isfinite(uv).all():
        cv2.circle(image, _pixel(uv), size, colour, 2, cv2.LINE_AA)


def draw_text(image: np.ndarray, lines: list[str], scale: float = 0.45) -> None:
    """Write `lines` in the top-left corner in place, white on a dark box."""
    font, thickness, pad = cv2.FONT_HERSHEY_SIMPLEX, 1, 4
    sizes = [cv2.getTextSize(line, font, scale, thickness)[0] for line in lines]
    line_height = max(h for _, h in sizes) + pad
    box_width = max(w for w, _ in sizes) + 2 * pad
    corner = image[: line_height * len(lines) + pad, :box_width]
    corner[:] = (corner * 0.35).astype(np.uint8)
    for i, line in enumerate(lines):
        cv2.putText(
            image, line, (pad, (i + 1) * line_height), font, scale, (255, 255, 255), thickness, cv2.LINE_AA
        )


def draw_overlay(
    image: np.ndarray,
    camera: Camera,
    cloud: np.ndarray | None = None,
    contact: np.ndarray | None = None,
    contact_point: np.ndarray | None = None,
    door_rotation: np.ndarray | None = None,
    chunk: np.ndarray | None = None,
    text: list[str] | None = None,
) -> np.ndarray:
    """A copy of `image` (H, W, 3) uint8 with the given quantities drawn over it.

    Args:
        camera: The camera that took `image` (any resolution of the same aspect ratio).
        cloud, contact: Door cloud (N, 3) [m] and its per-point contact probability or label (N,); the
            cloud is drawn only with `contact`, coloured by `CONTACT_COLORMAP`.
        contact_point: p* (3,) [m], a magenta ring.
        door_rotation: World-to-door rotation (3, 3), drawn as the door frame's axes at p*.
        chunk: (k, >= 3) end-effector positions of an action chunk [m], a cyan path.
        text: Lines written in the top-left corner.
    """
    out = np.ascontiguousarray(image).copy()
    height, width = out.shape[:2]
    if cloud is not None and contact is not None:
        order = np.argsort(contact, kind="stable")  # the likeliest contact points on top
        uv = project_points(np.asarray(cloud)[order], camera, height, width)[0]
        draw_points(out, uv, contact_colours(np.asarray(contact)[order]), radius=max(1, round(height / 200)))
    if chunk is not None and len(chunk):
        draw_polyline(out, project_points(np.asarray(chunk)[:, :3], camera, height, width)[0], CHUNK_COLOUR)
    if contact_point is not None:
        uv = project_points(contact_point, camera, height, width)[0][0]
        draw_marker(out, uv, CONTACT_POINT_COLOUR, size=max(4, round(height / 40)))
        if door_rotation is not None:
            draw_frame(out, camera, contact_point, door_rotation)
    if text:
        draw_text(out, text)
    return out
