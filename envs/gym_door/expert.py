"""Scripted door-opening expert on privileged state: approach, grasp the bar, pull along the arc, hold.

It reads `DoorEnv.privileged_state()` (door pose, hinge, this episode's grasp point on the handle) and
returns contract-format actions: absolute `pinch` targets in the base frame, rot6d, gripper opening.
"""

import numpy as np
from scipy.spatial.transform import Rotation

from gym_door.constants import GRIPPER_MAX_WIDTH
from gym_door.privileged import PrivilegedState
from gym_door.rotations import matrix_to_rot6d, rot6d_to_matrix, rotation_about_axis

# Phase durations [s] and motion parameters.
APPROACH_TIME = 1.5  # start pose -> pre-grasp
DESCEND_TIME = 1.0  # pre-grasp -> grasp
CLOSE_TIME = 0.6  # gripper closing on the bar
PREGRASP_DISTANCE = 0.10  # [m] back along the approach axis
TILT = np.deg2rad(15.0)  # gripper tilted about the bar so the wrist leans away from the panel
PULL_RATE = np.deg2rad(30.0)  # [rad/s] commanded opening speed
MAX_LEAD = np.deg2rad(8.0)  # command at most this far ahead of the measured hinge angle
FINAL_ANGLE = np.deg2rad(45.0)  # stop pulling here (success needs 25 deg)


def grasp_rotation_in_door() -> np.ndarray:
    """Gripper orientation (3, 3) in the door frame: pointing down at the bar, fingers closing along door X.

    Columns are the gripper's axes: x along -Y (the bar), y the finger axis (sign chosen to match the
    home pose, the same on every arm; it keeps the Panda's joint 7 mid-range), z the approach axis tilted
    by `TILT` towards the panel. The same rule works for the UR5e unchanged (`benchmarks/bench_env.py`).
    """
    cos, sin = np.cos(TILT), np.sin(TILT)
    return np.array([[0.0, -cos, -sin], [-1.0, 0.0, 0.0], [0.0, sin, -cos]])


def _min_jerk(tau: float) -> float:
    tau = float(np.clip(tau, 0.0, 1.0))
    return tau**3 * (10 - 15 * tau + 6 * tau**2)


def _interpolate(
    start: tuple[np.ndarray, np.ndarray], end: tuple[np.ndarray, np.ndarray], tau: float
) -> tuple[np.ndarray, np.ndarray]:
    """Min-jerk blend of two poses (position (3,), rotation (3, 3)); rotation along the geodesic."""
    s = _min_jerk(tau)
    delta = Rotation.from_matrix(start[1].T @ end[1]).as_rotvec()
    return start[0] + s * (end[0] - start[0]), start[1] @ Rotation.from_rotvec(s * delta).as_matrix()


class DoorExpert:
    """Grasp-and-pull policy with a fixed timeline (in seconds, so it works at any `fps`).

    Usage: `expert.reset(env.unwrapped.privileged_state())` after `env.reset`, then
    `env.step(expert.act(env.unwrapped.privileged_state()))` each step.

    Args:
        fps: control rate of the env [Hz].
    """

    def __init__(self, fps: int):
        self.fps = fps
        self._step = 0
        self._command_angle = 0.0
        self._start: tuple[np.ndarray, np.ndarray] | None = None
        self._grasp: tuple[np.ndarray, np.ndarray] | None = None
        self._hinge: tuple[np.ndarray, np.ndarray] | None = None
        self.grasp_point_local = np.zeros(3)

    def reset(self, state: PrivilegedState) -> None:
        """Plan the grasp on this episode's door from the state right after `env.reset`."""
        self._step = 0
        self._command_angle = state.door_angle
        self._start = (state.ee_pose[:3].astype(np.float64), rot6d_to_matrix(state.ee_pose[3:9]))
        # Grasp pose on the closed door; pulling rotates it about the hinge axis.
        closed = rotation_about_axis(state.hinge_axis, -state.door_angle)
        grasp_point = state.hinge_point + closed @ (state.grasp_point - state.hinge_point)
        self._grasp = (grasp_point, state.door_rotation_closed @ grasp_rotation_in_door())
        self._hinge = (state.hinge_point, state.hinge_axis)
        self.grasp_point_local = state.grasp_point_local.copy()

    def act(self, state: PrivilegedState) -> np.ndarray:
        """Next action, float32 (10,) `[xyz, rot6d, gripper opening]`."""
        if self._grasp is None or self._start is None or self._hinge is None:
            raise RuntimeError("DoorExpert.act() called before reset().")
        t = self._step / self.fps
        self._step += 1
        pregrasp = (self._grasp[0] - PREGRASP_DISTANCE * self._grasp[1][:, 2], self._grasp[1])
        width = GRIPPER_MAX_WIDTH
        if t < APPROACH_TIME:
            position, rotation = _interpolate(self._start, pregrasp, (t + 1 / self.fps) / APPROACH_TIME)
        elif t < APPROACH_TIME + DESCEND_TIME:
            position, rotation = _interpolate(
                pregrasp, self._grasp, (t + 1 / self.fps - APPROACH_TIME) / DESCEND_TIME
            )
        elif t < APPROACH_TIME + DESCEND_TIME + CLOSE_TIME:
            position, rotation = self._grasp
            width = 0.0
        else:
            self._command_angle = min(
                self._command_angle + PULL_RATE / self.fps, state.door_angle + MAX_LEAD, FINAL_ANGLE
            )
            position, rotation = self._swing(self._command_angle)
            width = 0.0
        return np.concatenate([position, matrix_to_rot6d(rotation), [width]]).astype(np.float32)

    def _swing(self, angle: float) -> tuple[np.ndarray, np.ndarray]:
        """The grasp pose carried around the hinge axis by `angle` [rad]."""
        hinge_point, hinge_axis = self._hinge
        turn = rotation_about_axis(hinge_axis, angle)
        return hinge_point + turn @ (self._grasp[0] - hinge_point), turn @ self._grasp[1]
