"""Varied gripper start poses for demonstrations: the home pose as a moved and turned door would see it.

A policy that acts in the door's frame only generalises to a door placement if it has seen the gripper
start where that placement puts it relative to the door. Moving the door by `d` and turning it by `theta`
about its handle puts the home pose at `R(-theta) (home - handle - d)` in the door's frame; the same
relative pose is reached with the door left in place by starting the gripper at

    start = pivot + Rz(yaw) (home - pivot + offset),    R_start = Rz(yaw) R_home,

with `pivot` the handle's (x, y), `yaw = -theta` and `offset = -d`. Sampling `offset` in a box and `yaw`
in an interval therefore covers every door placement within those ranges of the recorded one. Pure numpy.
"""

import numpy as np


def rotation_z(angle: float) -> np.ndarray:
    """Rotation (3, 3) by `angle` [rad] about the vertical (+Z, counter-clockwise seen from above)."""
    cos, sin = np.cos(angle), np.sin(angle)
    return np.array([[cos, -sin, 0.0], [sin, cos, 0.0], [0.0, 0.0, 1.0]])


def start_pose(
    home_position: np.ndarray,
    home_rotation: np.ndarray,
    pivot_xy: np.ndarray,
    offset: np.ndarray,
    yaw: float,
) -> tuple[np.ndarray, np.ndarray]:
    """The start pose of the gripper: home shifted by `offset` [m] (3,), then turned by `yaw` [rad] about
    the vertical through `pivot_xy` [m] (2,). Returns position (3,) [m] and rotation (3, 3), base frame."""
    pivot = np.array([pivot_xy[0], pivot_xy[1], 0.0])
    turn = rotation_z(yaw)
    position = pivot + turn @ (np.asarray(home_position) - pivot + np.asarray(offset))
    return position, turn @ np.asarray(home_rotation)


def sample_start_offset(
    rng: np.random.Generator, xyz_noise: np.ndarray, yaw_noise_deg: float
) -> tuple[np.ndarray, float]:
    """Uniform offset in the box +-`xyz_noise` [m] (3,) and yaw in +-`yaw_noise_deg`: ((3,) [m], [rad])."""
    offset = rng.uniform(-1.0, 1.0, size=3) * np.asarray(xyz_noise)
    yaw = np.deg2rad(rng.uniform(-1.0, 1.0) * yaw_noise_deg)
    return offset, float(yaw)
