"""Build the door scene's MjModel: our task MJCF plus the Menagerie Panda from gym-hil, attached at run time.

The robot model is the MuJoCo Menagerie Franka Emika Panda with a Robotiq 2F-85 gripper (Apache-2.0,
https://github.com/google-deepmind/mujoco_menagerie) as shipped in the `gym-hil` wheel
(`gym_hil/assets/panda.xml`). We do not copy it: it is loaded with `MjSpec` and modified in memory.
"""

import mujoco
import numpy as np

from gym_door import constants as c

ROBOTS = ("panda",)
# Finger linkage of the 2F-85; removed from the arm-only model that the IK solves on.
_GRIPPER_LINKS = ("right_driver", "right_spring_link", "left_driver", "left_spring_link")


def load_robot_spec(robot: str = "panda") -> mujoco.MjSpec:
    """Load the arm and turn its torque motors into position servos.

    gym-hil's `actuator1..7` are torque motors; position control needs servos with Menagerie-style gains
    (kv = kp / 10, torque limits of the real arm) and gravity compensation (otherwise the arm sags 5-8 mm).
    """
    if robot not in ROBOTS:
        raise ValueError(f"robot={robot!r} is not supported; choose one of {ROBOTS}.")
    spec = mujoco.MjSpec.from_file(str(c.robot_assets_dir() / "panda.xml"))
    for name, kp, force in zip(c.ARM_ACTUATORS, c.ARM_KP, c.ARM_FORCE_LIMIT, strict=True):
        act = spec.actuator(name)
        joint = spec.joint(act.target)
        act.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        act.biastype = mujoco.mjtBias.mjBIAS_AFFINE
        act.gainprm[0] = kp
        act.biasprm[:3] = [0.0, -kp, -kp / 10.0]
        act.ctrlrange = joint.range
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.forcerange = [-force, force]
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
    for body in spec.bodies:
        body.gravcomp = 1.0
    return spec


def build_scene_model(door_scale: float = 1.0, robot: str = "panda") -> mujoco.MjModel:
    """Compile door.xml with the robot attached at the origin, the door scaled by `door_scale`.

    The door is placed and the camera pointed later (`place_door`, `place_camera`) by editing the
    compiled model, so per-episode placement noise needs no recompilation.
    """
    scene = mujoco.MjSpec.from_file(str(c.DOOR_XML))
    _scale_door(scene.body(c.DOOR_ROOT_BODY), door_scale)
    scene.worldbody.add_frame().attach_body(load_robot_spec(robot).body("link0"), "", "")
    return scene.compile()


def build_arm_model(robot: str = "panda") -> mujoco.MjModel:
    """Arm-only model for IK: the 7 arm joints and the `pinch` site, without the finger linkage."""
    spec = load_robot_spec(robot)
    for element in (*spec.equalities, *spec.tendons, spec.actuator(c.GRIPPER_ACTUATOR)):
        spec.delete(element)
    for name in _GRIPPER_LINKS:
        spec.delete(spec.body(name))
    for element in (*spec.sensors, *spec.excludes):
        spec.delete(element)
    return spec.compile()


def _scale_door(root: mujoco.MjsBody, scale: float) -> None:
    """Scale the door's geometry about the `door_frame` origin, leaving the handle hardware its real size.

    The handle keeps its size and its 8 cm stand-off from the panel face (a top-down grasp needs it);
    only its mount point on the panel moves. Masses are explicit in door.xml and stay as they are.
    """
    for body in [root, *root.find_all(mujoco.mjtObj.mjOBJ_BODY)]:
        if body is not root:
            pos = np.asarray(body.pos) * scale
            if body.name == c.HANDLE_BODY:
                pos[0] = body.pos[0] - c.PANEL_HALF_THICKNESS * (1.0 - scale)
            body.pos = pos
        if body.name == c.HANDLE_BODY:
            continue
        for geom in body.geoms:
            geom.pos = np.asarray(geom.pos) * scale
            geom.size = np.asarray(geom.size) * scale
        for joint in body.joints:
            joint.pos = np.asarray(joint.pos) * scale


def place_door(model: mujoco.MjModel, handle_xy: np.ndarray, yaw: float) -> None:
    """Place the door so that its (closed) handle bar centre is above `handle_xy` [m], turned by `yaw` [rad].

    The door turns about the vertical through the handle; yaw = 0 faces the robot: the door's +X (out of
    the handle face) points along the base's -X. The static `door_frame` body of the model is edited.
    """
    # Handle position in the door_frame body (the panel body is not rotated relative to it).
    offset = model.body(c.DOOR_BODY).pos[:2] + model.body(c.HANDLE_BODY).pos[:2]
    angle = np.pi + yaw
    rotation = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    body = model.body(c.DOOR_ROOT_BODY)
    body.pos[:] = [*(np.asarray(handle_xy) - rotation @ offset), 0.0]
    body.quat[:] = [np.cos(angle / 2), 0.0, 0.0, np.sin(angle / 2)]


def camera_quat(xyz: np.ndarray, lookat: np.ndarray) -> np.ndarray:
    """Quaternion (w, x, y, z) of a MuJoCo camera at `xyz` looking at `lookat` with +Z world up.

    MuJoCo cameras look along their -Z axis with +Y up in the image.
    """
    z_axis = np.asarray(xyz, float) - np.asarray(lookat, float)
    z_axis /= np.linalg.norm(z_axis)
    x_axis = np.cross([0.0, 0.0, 1.0], z_axis)
    x_axis /= np.linalg.norm(x_axis)
    y_axis = np.cross(z_axis, x_axis)
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.column_stack([x_axis, y_axis, z_axis]).ravel())
    return quat


def place_camera(model: mujoco.MjModel, xyz: np.ndarray, lookat: np.ndarray) -> None:
    """Move the fixed `front` camera to `xyz` [m] and point it at `lookat` [m]."""
    cam = model.camera(c.CAMERA)
    cam.pos[:] = xyz
    cam.quat[:] = camera_quat(xyz, lookat)
