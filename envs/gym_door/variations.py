"""Door placements (the paper's Figure 4-2 variations), knob ranges and their validation; no MuJoCo here.

A placement is where the door stands in the robot base frame: `door_xy` [m] is the position of the centre
of the (closed) door's handle bar, seen from above, and `door_yaw_deg` turns the door about the vertical
through it (0 = the handle face looks straight at the robot, positive = counter-clockwise seen from above).
Placing by the handle keeps the ranges meaningful: what the arm must reach is the handle and its arc.
"""

from dataclasses import dataclass

import numpy as np

# Allowed ranges of the continuous knobs (inclusive). Every door in these ranges is in the arm's reach.
DOOR_X_RANGE = (0.45, 0.65)  # [m]
DOOR_Y_RANGE = (-0.30, 0.30)  # [m]
DOOR_YAW_DEG_RANGE = (-30.0, 30.0)  # [deg]
DOOR_SCALE_RANGE = (0.8, 1.2)
CAMERA_XYZ_RANGE = ((-1.5, 2.5), (-2.0, 2.0), (0.2, 2.5))  # [m] per axis
CAMERA_LOOKAT_RANGE = ((-0.5, 1.5), (-1.0, 1.0), (0.0, 1.5))  # [m] per axis
FPS_RANGE = (10, 20)  # [Hz]
# Gripper start-pose noise (`gym_door.start_pose`): most allowed half-widths of the offset [m] and the yaw.
START_XYZ_NOISE_MAX = (0.15, 0.35, 0.12)  # [m] per axis
START_YAW_NOISE_DEG_MAX = 40.0  # [deg]
# What covers every door placement in the knob ranges (the recorder's default): the ranges' half-widths
# about the training placement plus the placement noise; z covers the handle height over DOOR_SCALE_RANGE.
COVERING_START_XYZ_NOISE = (0.12, 0.32, 0.10)  # [m]
COVERING_START_YAW_NOISE_DEG = 35.0  # [deg]

# Per-episode placement noise, drawn uniformly from +-these bounds with the env's generator.
XY_NOISE = 0.02  # [m] per axis
YAW_NOISE_DEG = 3.0  # [deg]

DEFAULT_CAMERA_XYZ = (-0.35, -0.6, 1.2)
DEFAULT_CAMERA_LOOKAT = (0.55, -0.1, 0.45)


@dataclass(frozen=True)
class DoorPlacement:
    """Door frame pose in the base frame: `door_xy` [m] (2,), `door_yaw_deg` [deg]."""

    door_xy: tuple[float, float]
    door_yaw_deg: float


# 1 is the training placement; 2-4 are out of distribution (>= 15 cm moved and/or >= 20 deg turned).
VARIATIONS: dict[int, DoorPlacement] = {
    1: DoorPlacement(door_xy=(0.55, 0.00), door_yaw_deg=0.0),
    2: DoorPlacement(door_xy=(0.55, 0.20), door_yaw_deg=0.0),
    3: DoorPlacement(door_xy=(0.52, -0.05), door_yaw_deg=25.0),
    4: DoorPlacement(door_xy=(0.62, -0.15), door_yaw_deg=-20.0),
}


def _check_range(name: str, value: float, bounds: tuple[float, float]) -> float:
    value = float(value)
    if not (np.isfinite(value) and bounds[0] <= value <= bounds[1]):
        raise ValueError(f"{name}={value} is out of range; allowed [{bounds[0]}, {bounds[1]}].")
    return value


def _check_vector(name: str, value: tuple[float, ...], bounds: tuple[tuple[float, float], ...]) -> np.ndarray:
    array = np.asarray(value, dtype=np.float64)
    if array.shape != (len(bounds),):
        raise ValueError(f"{name} must have {len(bounds)} values, got {value!r}.")
    lows, highs = np.array([b[0] for b in bounds]), np.array([b[1] for b in bounds])
    if not (np.all(np.isfinite(array)) and np.all(array >= lows) and np.all(array <= highs)):
        allowed = " x ".join(f"[{lo}, {hi}]" for lo, hi in bounds)
        raise ValueError(f"{name}={tuple(array.tolist())} is out of range; allowed {allowed}.")
    return array


def resolve_placement(
    variation: int = 1,
    door_xy: tuple[float, float] | None = None,
    door_yaw_deg: float | None = None,
) -> DoorPlacement:
    """The nominal placement of `variation`, with `door_xy` / `door_yaw_deg` overriding it when given.

    Raises:
        ValueError: for an unknown variation or a knob outside its range.
    """
    if variation not in VARIATIONS:
        raise ValueError(f"variation={variation!r} is unknown; choose one of {sorted(VARIATIONS)}.")
    base = VARIATIONS[variation]
    xy = base.door_xy if door_xy is None else door_xy
    xy = _check_vector("door_xy", xy, (DOOR_X_RANGE, DOOR_Y_RANGE))
    yaw = _check_range(
        "door_yaw_deg", base.door_yaw_deg if door_yaw_deg is None else door_yaw_deg, DOOR_YAW_DEG_RANGE
    )
    return DoorPlacement(door_xy=(float(xy[0]), float(xy[1])), door_yaw_deg=yaw)


def placement_extremes(placement: DoorPlacement, noise: bool = True) -> list[tuple[np.ndarray, float]]:
    """The placement and, with `noise`, the 8 corners of its per-episode noise box: (handle xy [m], yaw [rad]).

    Whatever an episode draws lies inside this box, so what holds at its corners (the door clear of the arm)
    is checked there once instead of at every reset.
    """
    xy, yaw = np.asarray(placement.door_xy, dtype=np.float64), np.deg2rad(placement.door_yaw_deg)
    if not noise:
        return [(xy, float(yaw))]
    signs = [(sx, sy, st) for sx in (-1, 1) for sy in (-1, 1) for st in (-1, 1)]
    corners = [
        (xy + XY_NOISE * np.array([sx, sy]), float(yaw + np.deg2rad(YAW_NOISE_DEG) * st))
        for sx, sy, st in signs
    ]
    return [(xy, float(yaw)), *corners]


def validate_door_scale(door_scale: float) -> float:
    """Check the uniform door size factor against `DOOR_SCALE_RANGE`."""
    return _check_range("door_scale", door_scale, DOOR_SCALE_RANGE)


def validate_fps(fps: int) -> int:
    """Check the control rate [Hz] against `FPS_RANGE`."""
    if not (isinstance(fps, int | np.integer) and FPS_RANGE[0] <= fps <= FPS_RANGE[1]):
        raise ValueError(f"fps={fps!r} is out of range; allowed integers [{FPS_RANGE[0]}, {FPS_RANGE[1]}].")
    return int(fps)


def validate_camera(
    camera_xyz: tuple[float, float, float], camera_lookat: tuple[float, float, float]
) -> tuple[np.ndarray, np.ndarray]:
    """Check the camera position and look-at point [m]; the view may not be vertical (up is undefined)."""
    xyz = _check_vector("camera_xyz", camera_xyz, CAMERA_XYZ_RANGE)
    lookat = _check_vector("camera_lookat", camera_lookat, CAMERA_LOOKAT_RANGE)
    if np.linalg.norm((xyz - lookat)[:2]) < 0.05:
        raise ValueError(
            f"camera_xyz={tuple(xyz)} and camera_lookat={tuple(lookat)} must be >= 0.05 m apart horizontally."
        )
    return xyz, lookat


def camera_faces_handle(camera_xyz: np.ndarray, handle_xy: np.ndarray, yaw: float) -> bool:
    """Whether the camera is on the handle's side of the closed door, i.e. in front of the bar's vertical plane.

    The handle face looks along (-cos yaw, -sin yaw) in the base frame (towards the robot at yaw 0; `yaw` in
    rad, as `scene.place_door` turns the door). A camera behind that plane sees the panel's back and none of
    the handle.
    """
    face = np.array([-np.cos(yaw), -np.sin(yaw)])
    return float(np.dot(np.asarray(camera_xyz, dtype=np.float64)[:2] - np.asarray(handle_xy), face)) > 0.0


def sample_placement(nominal: DoorPlacement, rng: np.random.Generator) -> tuple[np.ndarray, float]:
    """Nominal placement plus uniform noise: returns (xy [m] (2,), yaw [rad])."""
    xy = np.asarray(nominal.door_xy) + rng.uniform(-XY_NOISE, XY_NOISE, size=2)
    yaw = np.deg2rad(nominal.door_yaw_deg + rng.uniform(-YAW_NOISE_DEG, YAW_NOISE_DEG))
    return xy, float(yaw)


def validate_start_noise(
    xyz_noise: tuple[float, float, float], yaw_noise_deg: float
) -> tuple[np.ndarray, float]:
    """Check the start-pose noise half-widths: offset [m] per axis and yaw [deg] (0 = the home pose)."""
    xyz = _check_vector("start_xyz_noise", xyz_noise, tuple((0.0, hi) for hi in START_XYZ_NOISE_MAX))
    yaw = _check_range("start_yaw_noise_deg", yaw_noise_deg, (0.0, START_YAW_NOISE_DEG_MAX))
    return xyz, yaw
