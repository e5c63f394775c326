"""Build the door scene's MjModel: our task MJCF plus a Menagerie arm with the 2F-85, attached at run time.

The arm models (`gym_door.robots`) are loaded with `MjSpec` from the wheels that ship them and modified in
memory: their actuators become position servos with the description's gains, and their bodies are
gravity-compensated.
"""

import mujoco
import numpy as np

from gym_door import constants as c
from gym_door import mesh_lod
from gym_door.robots import get_robot


def load_robot_spec(robot: str = "panda") -> mujoco.MjSpec:
    """Load the arm and make its actuators position servos with the gains and limits of its description.

    gym-hil's Panda has torque motors and the UR5e's Menagerie servos are set to their own gains again, so
    every arm is set up the same way. Gravity compensation on every body keeps the servos from sagging
    under gravity (measured at home without it: 2.9 mm on the Panda, 4.0 mm on the UR5e).
    """
    arm = get_robot(robot)
    spec = arm.load_spec()
    for name, kp, kv, force in zip(arm.actuators, arm.kp, arm.kv, arm.force_limit, strict=True):
        act = spec.actuator(name)
        joint = spec.joint(act.target)
        act.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        act.biastype = mujoco.mjtBias.mjBIAS_AFFINE
        act.gainprm[0] = kp
        act.biasprm[:3] = [0.0, -kp, -kv]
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
    robot_spec = load_robot_spec(robot)
    # Render-only: the physics keeps the collision meshes, their masses and contacts.
    mesh_lod.decimate_visual_meshes(robot_spec)
    mesh_lod.add_sensing_stand_ins(robot_spec)
    scene.worldbody.add_frame().attach_body(robot_spec.body(get_robot(robot).base_body), "", "")
    return scene.compile()


def build_arm_model(robot: str = "panda") -> mujoco.MjModel:
    """Arm-only model for IK: the arm joints and the `pinch` site, without the finger linkage."""
    spec = load_robot_spec(robot)
    for element in (*spec.equalities, *spec.tendons, spec.actuator(c.GRIPPER_ACTUATOR)):
        spec.delete(element)
    for name in get_robot(robot).gripper_links:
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


def door_arm_overlap(model: mujoco.MjModel, arm_qpos_adr: np.ndarray, arm_qpos: np.ndarray) -> float:
    """Deepest penetration [m] between the door (frame, panel, handle) and the arm at `arm_qpos`; 0 if clear.

    Evaluated on a scratch `MjData` with the door closed where `place_door` last put it, so a placement
    that puts the door through the arm (the corner of the knob ranges nearest the robot) is found before
    any episode runs in it.
    """
    data = mujoco.MjData(model)
    data.qpos[arm_qpos_adr] = arm_qpos
    mujoco.mj_forward(model, data)
    # Door geoms: those under the `door_frame` body, a child of the world (MuJoCo's `body_rootid`).
    door = model.body_rootid[model.geom_bodyid] == model.body(c.DOOR_ROOT_BODY).id
    deepest = 0.0
    for contact in data.contact[: data.ncon]:
        # One side on the door, the other on the robot (the world body holds only the floor).
        geoms = contact.geom1, contact.geom2
        if door[geoms[0]] != door[geoms[1]] and 0 not in model.geom_bodyid[list(geoms)]:
            deepest = max(deepest, -float(contact.dist))
    return deepest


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
