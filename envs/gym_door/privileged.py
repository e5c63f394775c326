"""Simulator ground truth about the door and the gripper: what the expert and `info` may use, never a policy."""

from dataclasses import dataclass

import mujoco
import numpy as np

from gym_door import constants as c
from gym_door.rotations import matrix_to_rot6d


@dataclass(frozen=True)
class PrivilegedState:
    """Ground-truth state at one control step, all in the robot base frame.

    Attributes:
        door_angle: hinge angle [rad], 0 = closed, positive = open towards the robot.
        door_pose: (7,) xyz [m] + quaternion wxyz of the door panel body.
        door_rotation: (3, 3) `R_door`, door-to-base rotation (columns: door X, Y = Z x X, Z = hinge axis).
        handle_pose: (7,) xyz [m] + quaternion wxyz of the handle body (bar centre, axes as the door's).
        hinge_point: (3,) a point on the hinge axis [m]. hinge_axis: (3,) unit vector (up).
        grasp_point_local: (3,) this episode's grasp point on the bar axis, handle frame [m].
        grasp_point: (3,) the grasp point in the base frame [m] (moves with the door).
        ee_pose: (10,) the pose vector of the gripper (position, rot6d, opening), as `agent_pos`.
        door_rotation_closed: (3, 3) `R_door` with the door closed (the door frame body's rotation).
    """

    door_angle: float
    door_pose: np.ndarray
    door_rotation: np.ndarray
    handle_pose: np.ndarray
    hinge_point: np.ndarray
    hinge_axis: np.ndarray
    grasp_point_local: np.ndarray
    grasp_point: np.ndarray
    ee_pose: np.ndarray
    door_rotation_closed: np.ndarray


def gripper_width(data: mujoco.MjData) -> float:
    """Distance between the inner faces of the two finger pads [m]."""
    left, right = (data.geom(name).xpos for name in c.PAD_GEOMS)
    return float(max(np.linalg.norm(right - left) - 2 * c.PAD_HALF_THICKNESS, 0.0))


def ee_pose(data: mujoco.MjData) -> np.ndarray:
    """Pose vector (10,) float32 of the gripper: `pinch` position, rot6d, pad distance."""
    site = data.site(c.EE_SITE)
    rot6d = matrix_to_rot6d(site.xmat.reshape(3, 3))
    return np.concatenate([site.xpos, rot6d, [gripper_width(data)]]).astype(np.float32)


def read_privileged_state(
    model: mujoco.MjModel, data: mujoco.MjData, grasp_point_local: np.ndarray
) -> PrivilegedState:
    """Collect the door's and the gripper's ground truth from the current simulation state."""
    door, handle = data.body(c.DOOR_BODY), data.body(c.HANDLE_BODY)
    hinge = model.joint(c.HINGE_JOINT)
    handle_rotation = handle.xmat.reshape(3, 3)
    return PrivilegedState(
        door_angle=float(data.qpos[hinge.qposadr[0]]),
        door_pose=np.concatenate([door.xpos, door.xquat]).astype(np.float32),
        door_rotation=door.xmat.reshape(3, 3).copy(),
        handle_pose=np.concatenate([handle.xpos, handle.xquat]).astype(np.float32),
        hinge_point=data.xanchor[hinge.id].copy(),
        hinge_axis=data.xaxis[hinge.id].copy(),
        grasp_point_local=np.asarray(grasp_point_local, dtype=np.float64).copy(),
        grasp_point=handle.xpos + handle_rotation @ grasp_point_local,
        ee_pose=ee_pose(data),
        door_rotation_closed=data.body(c.DOOR_ROOT_BODY).xmat.reshape(3, 3).copy(),
    )
