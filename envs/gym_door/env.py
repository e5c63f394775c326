"""`DoorEnv`: a Franka Panda or a UR5e opens a hinged door by its handle, observed by one fixed camera."""

import warnings
from typing import Any, ClassVar

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from gym_door import constants as c
from gym_door import scene, sensing, start_pose
from gym_door import variations as v
from gym_door.controller import WORKSPACE_HIGH, WORKSPACE_LOW, ArmController, gripper_ctrl
from gym_door.depth_noise import get_depth_noise
from gym_door.privileged import PrivilegedState, gripper_width, read_privileged_state
from gym_door.rendering import CameraRenderer
from gym_door.robots import get_robot
from gym_door.rotations import rot6d_to_matrix
from gym_door.self_filter import DEFAULT_MARGIN, SelfFilter, validate_margin

OBS_TYPES = ("full", "clouds", "state")
CLOUD_BOUND = 5.0  # [m] every rendered geom is closer than this to the base
START_POSE_DRAWS = 50  # draws of a reachable start pose at reset before giving up
GRASP_OFFSET_RANGE = 0.02  # [m] the grasp point is drawn uniformly within +-this along the bar, per episode
# [m] deepest door-arm penetration at home that counts as touching, not overlapping
DOOR_ARM_TOLERANCE = 0.001
# [m] a crop box whose floor is above this leaves out the rendered floor's exact points (z = 0 to ~2 um)
FLOOR_CLEARANCE = 0.001


class DoorEnv(gym.Env):
    """Door opening with a position-controlled arm: absolute end-effector targets executed by mink IK.

    Action: float32 (10,) `[x, y, z, rot6d (6), gripper opening]`, target of the `pinch` site in the base
    frame [m] and the pad distance [m] (0 closed, 0.085 open). Each control step runs the IK and
    `0.002 s * round(1 / (fps * 0.002))` of physics, interpolating the joint targets. A target outside the
    workspace box or not reachable is clamped and the episode goes on (`info["ik_clamped"]`).

    Observations (`obs_type="full"`): `agent_pos` (10,), `point_cloud` (num_points, 3) of the door panel and
    handle, `scene_point_cloud` (scene_num_points, 3), `pixels` {`front`, `front_depth`} uint8
    (H, W, 3); `"clouds"` drops `pixels` (no colour render), `"state"` keeps only `agent_pos` and renders
    nothing (fast; `info` then has no `contact_label`). Clouds come from one depth + segmentation render
    of size (H, W) * cloud_render_scale: at the default 128 x 128 and camera the door covers ~1,500-2,700
    pixels, so 1024 distinct door points are normally available (fewer are padded, see
    `sensing.farthest_point_sample`).

    Door cloud (`cloud_source`): "mask" takes the pixels that the renderer's segmentation says are the door
    panel and handle. "crop" senses as a real robot does, from the depth alone: the points inside the crop box
    (`crop_box_low`, `crop_box_high`; its low z cuts the floor), less the robot's own points, which a
    self-filter finds from the arm's collision geometry placed by forward kinematics at the current joint
    positions (`gym_door.self_filter`), less what lies behind the door's face (`crop_behind_face`) and the
    points with no other near them (`crop_isolated_radius`: depth noise's strays off the arm and the floor);
    whatever
    else is in the box (the door frame in the panel's plane) stays. `depth_noise`
    "realsense_d435" gives the rendered depth a stereo camera's errors and holes before anything is made
    from it (both clouds and the depth image; `gym_door.depth_noise`). With either, the sensing render draws
    the floor, as a camera sees it (except for a crop from exact depth without `obs_depth`, whose clouds the floor
    cannot change), and the scene cloud cuts it at the crop box's low z when there is noise.

    Reward: 1.0 on every step once the door has been >= 25 deg open, else 0.0. With `terminate_on_success`
    (the default, as in gym-aloha and gym-pusht) an episode terminates at the first such step, so an
    evaluation does not simulate the hold phase; otherwise (the recorder, which keeps the paper's full
    T = 180 steps) only the registered TimeLimit ends it, after 180 control steps.

    Args:
        variation: named door placement 1-4 (`gym_door.variations.VARIATIONS`).
        fps: control rate [Hz], 10-20.
        obs_type: "full", "clouds" or "state".
        observation_height, observation_width: image size [px] of `pixels`.
        render_height, render_width: size [px] of `render()`'s image (the videos of `lerobot-eval`), rendered
            only when `render()` is called, so it does not change the observations or their cost.
        cloud_render_scale: the depth/segmentation image deprojected into the clouds is this many times
            larger than the images (more door points at small image sizes).
        num_points, scene_num_points: sizes of `point_cloud` and `scene_point_cloud`.
        obs_contact_label: also put `contact_label` (num_points,) into observations (oracle ablation).
        cloud_source: "mask" or "crop" (see Door cloud). depth_noise: "none" or "realsense_d435".
        crop_box_low, crop_box_high: the crop box's corners in the base frame [m] (3,), default
            `sensing.CROP_BOX_LOW` / `CROP_BOX_HIGH`, which hold the door of every knob setting.
        self_filter_margin: how far around the arm's geoms points count as the robot's [m].
        crop_behind_face: points more than this [m] behind the door's face, as the camera sees it, leave the
            crop cloud (the door frame behind an opened panel, `gym_door.panel_face`); None keeps them.
        crop_isolated_radius: crop points with no other point within this [m] leave the crop cloud (stray
            depth samples, `sensing.isolated_points`); None keeps them.
        obs_joint_positions: also put `joint_positions` (n_joints + 1,) float32 into observations: the arm's
            joints [rad] and the pad distance [m], what the self-filter is placed with (and what a real robot
            gives the `objectcentric_depth_to_cloud` processor step).
        obs_depth: also put `depth` (H, W) float32 [m] into observations: the depth image the clouds were made
            from (noisy when `depth_noise` is set; holes 0), at the clouds' render size; `camera_calibration()`
            gives its intrinsics and pose.
        door_xy, door_yaw_deg: override the variation's placement: where the handle bar's centre is [m] and
            the door's turn about it [deg] (ranges in `gym_door.variations`).
        door_scale: uniform size factor of the door and frame (the handle keeps its size).
        camera_xyz, camera_lookat: camera position and the point it looks at [m].
        robot: arm with the Robotiq 2F-85, a key of `gym_door.robots.ROBOTS`: "panda" or "ur5e".
        placement_noise: add the per-episode noise (+-2 cm, +-3 deg) to the placement.
        start_xyz_noise, start_yaw_noise_deg: half-widths of a seeded random gripper start pose [m] (3,)
            and [deg], 0 = the home pose (evaluation). The gripper starts where the home pose would be
            relative to a door moved by up to these and turned about its handle (`gym_door.start_pose`);
            the recorder's defaults cover every placement in the knob ranges.
        terminate_on_success: end the episode as soon as the door is open (see Reward).
        render_mode: "rgb_array".
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 10}
    # `lerobot-eval` asks every sub-env for these; in an AsyncVectorEnv a missing one kills the worker.
    task: ClassVar[str] = "OpenDoor-v0"
    task_description: ClassVar[str] = c.TASK

    def __init__(
        self,
        variation: int = 1,
        fps: int = 10,
        obs_type: str = "full",
        observation_height: int = 128,
        observation_width: int = 128,
        render_height: int = 384,
        render_width: int = 384,
        cloud_render_scale: int = 1,
        num_points: int = 1024,
        scene_num_points: int = 1024,
        obs_contact_label: bool = False,
        cloud_source: str = "mask",
        depth_noise: str = "none",
        crop_box_low: tuple[float, float, float] = tuple(sensing.CROP_BOX_LOW),
        crop_box_high: tuple[float, float, float] = tuple(sensing.CROP_BOX_HIGH),
        self_filter_margin: float = DEFAULT_MARGIN,
        crop_behind_face: float | None = sensing.BEHIND_FACE_DEPTH,
        crop_isolated_radius: float | None = sensing.ISOLATED_RADIUS,
        obs_joint_positions: bool = False,
        obs_depth: bool = False,
        door_xy: tuple[float, float] | None = None,
        door_yaw_deg: float | None = None,
        door_scale: float = 1.0,
        camera_xyz: tuple[float, float, float] = v.DEFAULT_CAMERA_XYZ,
        camera_lookat: tuple[float, float, float] = v.DEFAULT_CAMERA_LOOKAT,
        robot: str = "panda",
        placement_noise: bool = True,
        start_xyz_noise: tuple[float, float, float] = (0.0, 0.0, 0.0),
        start_yaw_noise_deg: float = 0.0,
        terminate_on_success: bool = True,
        render_mode: str | None = "rgb_array",
    ):
        if obs_type not in OBS_TYPES:
            raise ValueError(f"obs_type={obs_type!r} is unknown; choose one of {OBS_TYPES}.")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode={render_mode!r} is unsupported; use 'rgb_array'.")
        for name, value in [
            ("observation_height", observation_height),
            ("observation_width", observation_width),
            ("render_height", render_height),
            ("render_width", render_width),
            ("cloud_render_scale", cloud_render_scale),
            ("num_points", num_points),
            ("scene_num_points", scene_num_points),
        ]:
            if not (isinstance(value, int | np.integer) and value >= 1):
                raise ValueError(f"{name}={value!r} must be a positive integer.")
        if max(observation_height, observation_width) * cloud_render_scale > 640:
            raise ValueError("observation size * cloud_render_scale must be <= 640 px (offscreen buffer).")
        if max(render_height, render_width) > 640:
            raise ValueError(
                f"render_height={render_height}, render_width={render_width} must be <= 640 px (offscreen buffer)."
            )
        self.arm = get_robot(robot)
        self.cloud_source = sensing.validate_cloud_source(cloud_source)
        self.depth_noise = get_depth_noise(depth_noise)
        self.crop_box_low, self.crop_box_high = sensing.validate_box(crop_box_low, crop_box_high)
        validate_margin(self_filter_margin)
        self.crop_behind_face = sensing.validate_behind_face(crop_behind_face)
        self.crop_isolated_radius = sensing.validate_isolated_radius(crop_isolated_radius)
        self.self_filter = SelfFilter(robot, self_filter_margin) if cloud_source == "crop" else None
        self.obs_joint_positions, self.obs_depth = obs_joint_positions, obs_depth
        # A camera sees the floor: drawn in the clouds' render unless the depth is exact and the floor can change
        # neither cloud (the mask's door cloud; a crop without a depth observation, `_floor_left_out`): leaving it
        # out then gives the same clouds, faster (`gym_door.rendering`).
        self._floor_in_clouds = cloud_source == "crop" or self.depth_noise is not None
        self._scene_box_low = sensing.SCENE_BOX_LOW.copy()
        if self.depth_noise is not None:  # the floor's noisy points reach above the exact cut
            self._scene_box_low[2] = max(self._scene_box_low[2], self.crop_box_low[2])
        self.fps = v.validate_fps(fps)
        self.placement = v.resolve_placement(variation, door_xy, door_yaw_deg)
        self.door_scale = v.validate_door_scale(door_scale)
        self._camera_xyz, self._camera_lookat = v.validate_camera(camera_xyz, camera_lookat)
        self.variation, self.obs_type, self.render_mode = variation, obs_type, render_mode
        self.placement_noise, self.obs_contact_label = placement_noise, obs_contact_label
        self.start_xyz_noise, self.start_yaw_noise_deg = v.validate_start_noise(
            start_xyz_noise, start_yaw_noise_deg
        )
        self.terminate_on_success = terminate_on_success
        self.image_size = (observation_height, observation_width)
        self.render_size = (render_height, render_width)
        self.cloud_size = (observation_height * cloud_render_scale, observation_width * cloud_render_scale)
        self.num_points, self.scene_num_points = num_points, scene_num_points
        self.metadata = {**self.metadata, "render_fps": self.fps}

        self.model = scene.build_scene_model(self.door_scale, robot)
        self.data = mujoco.MjData(self.model)
        scene.place_camera(self.model, self._camera_xyz, self._camera_lookat)
        self.n_substeps = max(1, round(1.0 / (self.fps * self.model.opt.timestep)))
        self._ramp_fractions = (np.arange(1, self.n_substeps + 1) / self.n_substeps)[:, None]
        self.controller = ArmController(
            scene.build_arm_model(robot),
            dict(zip(self.arm.joints, self.arm.max_velocity, strict=True)),
            self.n_substeps * self.model.opt.timestep,
        )
        self._arm_qpos = np.array([self.model.joint(j).qposadr[0] for j in self.arm.joints])
        self._arm_ctrl = np.array([self.model.actuator(a).id for a in self.arm.actuators])
        self._gripper_ctrl = self.model.actuator(c.GRIPPER_ACTUATOR).id
        self._hinge_qpos = self.model.joint(c.HINGE_JOINT).qposadr[0]
        self._door_geoms = np.array([self.model.geom(g).id for g in c.DOOR_GEOMS])
        self._check_door_clears_arm()
        self._warn_if_camera_behind_door()
        self._warn_if_handle_out_of_view()
        self._camera_id = self.model.camera(c.CAMERA).id
        self._renderer: CameraRenderer | None = None
        self._frame: np.ndarray | None = None
        self._render_frame: np.ndarray | None = None
        self.grasp_point_local = np.zeros(3)
        self._is_success = False
        self.observation_space = self._make_observation_space()
        low = np.concatenate([WORKSPACE_LOW, -np.ones(6), [0.0]]).astype(np.float32)
        high = np.concatenate([WORKSPACE_HIGH, np.ones(6), [c.GRIPPER_MAX_WIDTH]]).astype(np.float32)
        self.action_space = spaces.Box(low, high, dtype=np.float32)

    def _check_door_clears_arm(self) -> None:
        """Reject a placement whose closed door cuts through the arm at its home pose.

        The knob ranges are a box; in its corner nearest the robot (x small, y large, yaw negative) the
        panel runs from the handle back through the arm. Episodes there start in interpenetration and the
        arm is jammed, so they measure nothing. Checked at the corners of the placement noise too.
        """
        home = np.asarray(self.arm.home_qpos, dtype=np.float64)
        for xy, yaw in v.placement_extremes(self.placement, self.placement_noise):
            scene.place_door(self.model, xy, yaw)
            depth = scene.door_arm_overlap(self.model, self._arm_qpos, home)
            if depth > DOOR_ARM_TOLERANCE:
                noise = " with its placement noise" if self.placement_noise else ""
                raise ValueError(
                    f"door_xy={self.placement.door_xy}, door_yaw_deg={self.placement.door_yaw_deg} "
                    f"(door_scale={self.door_scale}, robot={self.arm.name!r}): the closed door{noise} "
                    f"overlaps the arm at its home pose by {100 * depth:.1f} cm. Move the door away from the "
                    "robot (larger x, smaller y or a larger yaw)."
                )

    def _warn_if_camera_behind_door(self) -> None:
        """Warn when the camera sees the closed door from behind at some placement of the episodes.

        Such a camera is within the knob ranges, and its episodes are valid, but the handle is in none of its
        clouds or images: a policy that finds the handle has nothing to find (docs/door-world.md, Placements).
        """
        for xy, yaw in v.placement_extremes(self.placement, self.placement_noise):
            if not v.camera_faces_handle(self._camera_xyz, xy, yaw):
                warnings.warn(
                    f"camera_xyz={tuple(self._camera_xyz.tolist())} is behind the door at door_xy="
                    f"{tuple(np.round(xy, 3).tolist())}, door_yaw_deg={np.rad2deg(yaw):.1f}: the handle faces "
                    "away from it, so the observations do not show the handle. Put the camera on the robot's "
                    "side of the door.",
                    stacklevel=3,
                )
                return

    def _warn_if_handle_out_of_view(self) -> None:
        """Warn when the handle lies outside the camera's image at some placement of the episodes.

        A camera close to the door or looking past it (`camera_lookat`) can cut the handle off: its episodes are
        valid, but the observations do not show the handle, as with a camera behind the door.
        """
        data = mujoco.MjData(self.model)
        camera = self.model.camera(c.CAMERA).id
        for xy, yaw in v.placement_extremes(self.placement, self.placement_noise):
            scene.place_door(self.model, xy, yaw)
            mujoco.mj_kinematics(self.model, data)
            mujoco.mj_camlight(self.model, data)  # the camera's pose
            handle = data.body(c.HANDLE_BODY).xpos
            cam_mat = data.cam_xmat[camera].reshape(3, 3)
            if not sensing.in_image(
                handle, self.model.cam_fovy[camera], data.cam_xpos[camera], cam_mat, *self.image_size
            ):
                warnings.warn(
                    f"camera_xyz={tuple(self._camera_xyz.tolist())}, camera_lookat="
                    f"{tuple(self._camera_lookat.tolist())}: the handle at {tuple(np.round(handle, 3).tolist())} "
                    f"(door_xy={tuple(np.round(xy, 3).tolist())}, door_yaw_deg={np.rad2deg(yaw):.1f}) is outside "
                    "the camera's image, so the observations do not show it. Point the camera at the door.",
                    stacklevel=3,
                )
                return

    def _make_observation_space(self) -> spaces.Dict:
        def cloud(n: int) -> spaces.Box:
            return spaces.Box(-CLOUD_BOUND, CLOUD_BOUND, shape=(n, 3), dtype=np.float32)

        low = np.array([-2.0] * 3 + [-1.0] * 6 + [0.0], dtype=np.float32)
        high = np.array([2.0] * 3 + [1.0] * 6 + [0.1], dtype=np.float32)
        obs = {"agent_pos": spaces.Box(low, high, dtype=np.float32)}
        if self.obs_type != "state":
            obs["point_cloud"] = cloud(self.num_points)
            obs["scene_point_cloud"] = cloud(self.scene_num_points)
            if self.obs_contact_label:
                obs["contact_label"] = spaces.Box(0.0, 1.0, shape=(self.num_points,), dtype=np.float32)
            if self.obs_depth:
                obs["depth"] = spaces.Box(0.0, np.inf, shape=self.cloud_size, dtype=np.float32)
        if self.obs_joint_positions:
            n = len(self.arm.joints) + 1
            obs["joint_positions"] = spaces.Box(-2 * np.pi, 2 * np.pi, shape=(n,), dtype=np.float32)
        if self.obs_type == "full":
            image = spaces.Box(0, 255, shape=(*self.image_size, 3), dtype=np.uint8)
            obs["pixels"] = spaces.Dict({"front": image, "front_depth": image})
        return spaces.Dict(obs)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        mujoco.mj_resetData(self.model, self.data)
        if self.placement_noise:
            xy, yaw = v.sample_placement(self.placement, self.np_random)
        else:
            xy, yaw = np.asarray(self.placement.door_xy), np.deg2rad(self.placement.door_yaw_deg)
        scene.place_door(self.model, xy, yaw)
        self.grasp_point_local = np.array([0.0, self.np_random.uniform(-1, 1) * GRASP_OFFSET_RANGE, 0.0])
        home = np.asarray(self.arm.home_qpos, dtype=np.float64)
        q_start = self._start_qpos(xy, home)
        self.data.qpos[self._arm_qpos] = q_start
        self.data.ctrl[self._arm_ctrl] = q_start
        self.data.ctrl[self._gripper_ctrl] = gripper_ctrl(c.GRIPPER_MAX_WIDTH)
        mujoco.mj_forward(self.model, self.data)
        self.controller.reset(q_start, posture=home)
        self._is_success = False
        return self._observe(ik_clamped=False)

    def _start_qpos(self, handle_xy: np.ndarray, home: np.ndarray) -> np.ndarray:
        """Arm joints at reset: the home pose, or with start-pose noise a seeded pose around it."""
        if not (self.start_xyz_noise.any() or self.start_yaw_noise_deg > 0):
            return home  # draws nothing, so episodes without the knob keep their seeds' outcomes
        self.controller.reset(home)
        home_pose = self.controller.pose()
        # Some poses of the range lie outside the arm's reach (far corners turned away): draw again.
        for _ in range(START_POSE_DRAWS):
            offset, yaw = start_pose.sample_start_offset(
                self.np_random, self.start_xyz_noise, self.start_yaw_noise_deg
            )
            position, rotation = start_pose.start_pose(*home_pose, handle_xy, offset, yaw)
            try:
                return self.controller.settle(position, rotation, home)
            except ValueError:
                continue
        raise RuntimeError(f"No reachable start pose in {START_POSE_DRAWS} draws: reduce the start noise.")

    def step(self, action: np.ndarray):
        action = self._check_action(action)
        q_target, clamped = self.controller.solve(action[:3], rot6d_to_matrix(action[3:9]))
        q_start = self.data.ctrl[self._arm_ctrl]
        self.data.ctrl[self._gripper_ctrl] = gripper_ctrl(action[9])
        # Ramp the joint targets over the control period: smoother than a step for the stiff servos.
        ramp = q_start + (q_target - q_start) * self._ramp_fractions
        for q in ramp:
            self.data.ctrl[self._arm_ctrl] = q
            mujoco.mj_step(self.model, self.data)
        obs, info = self._observe(ik_clamped=clamped)
        terminated = self.terminate_on_success and self._is_success
        return obs, float(self._is_success), terminated, False, info

    def _check_action(self, action: np.ndarray) -> np.ndarray:
        action = np.asarray(action, dtype=np.float64)
        if action.shape != (10,):
            raise ValueError(f"action must have shape (10,) [xyz, rot6d, gripper], got {action.shape}.")
        if not np.all(np.isfinite(action)):
            raise ValueError(f"action must be finite, got {action.tolist()}.")
        return action

    def _observe(self, ik_clamped: bool) -> tuple[dict[str, Any], dict[str, Any]]:
        state = self.privileged_state()
        self._is_success |= bool(state.door_angle >= c.SUCCESS_ANGLE)
        self._frame = self._render_frame = None
        obs: dict[str, Any] = {"agent_pos": state.ee_pose}
        if self.obs_joint_positions:
            obs["joint_positions"] = self.joint_positions()
        info: dict[str, Any] = {
            "is_success": self._is_success,
            "door_angle": state.door_angle,
            "door_pose": state.door_pose,
            "handle_pose": state.handle_pose,
            "grasp_point": state.grasp_point.astype(np.float32),
            "ik_clamped": ik_clamped,
        }
        if self.obs_type != "state":
            depth, cloud, scene_cloud = self._sense()
            label = sensing.contact_label(cloud, state.grasp_point)
            obs["point_cloud"], obs["scene_point_cloud"] = cloud, scene_cloud
            info["contact_label"] = label
            if self.obs_contact_label:
                obs["contact_label"] = label
            if self.obs_depth:
                obs["depth"] = np.ascontiguousarray(depth)
            if self.obs_type == "full":
                self._frame = self._get_renderer().rgb(self.data, *self.image_size)
                # Nearest-neighbour downsampling of the larger sensing render to the image size.
                k = self.cloud_size[0] // self.image_size[0]
                depth = depth[k // 2 :: k, k // 2 :: k]
                obs["pixels"] = {"front": self._frame, "front_depth": sensing.encode_depth(depth)}
        return obs, info

    def _sense(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Render depth + segmentation; return the depth [m] and the door and scene clouds (float32)."""
        # The exact clouds of the mask crop the floor away: only the full observation's depth image shows it.
        floor = self.obs_type == "full" or (self._floor_in_clouds and not self._floor_left_out())
        if self.self_filter is not None:  # the crop needs no geom ids: a cheaper pass, the same depth
            depth, drawn, floor_seen = self._get_renderer().depth_and_drawn(
                self.data, *self.cloud_size, floor
            )
            if self._floor_below_boxes():
                drawn &= ~floor_seen  # points that neither cloud keeps: not deprojected
        else:
            depth, geom_ids = self._get_renderer().depth_and_geoms(self.data, *self.cloud_size, floor=floor)
            drawn = geom_ids >= 0
        if self.depth_noise is not None:
            depth = self.depth_noise.apply(depth, self._intrinsics(), self.np_random)
            drawn &= depth > 0  # the camera's holes
            if (
                self.self_filter is not None
            ):  # below the crop box's floor (and the scene box's, at or above it)
                drawn &= sensing.at_or_above(
                    depth,
                    self._intrinsics(),
                    self.data.cam_xpos[self._camera_id],
                    sensing.optical_rotation(self.data.cam_xmat[self._camera_id].reshape(3, 3)),
                    self.crop_box_low[2],
                )
        points = sensing.depth_to_points(
            depth,
            self.model.cam_fovy[self._camera_id],
            self.data.cam_xpos[self._camera_id],
            self.data.cam_xmat[self._camera_id].reshape(3, 3),
            mask=drawn,
        )
        if self.self_filter is not None:
            self.self_filter.place(self.joint_positions())
            door_points = sensing.crop_door_points(
                points,
                self.crop_box_low,
                self.crop_box_high,
                self.self_filter.contains,
                self.data.cam_xpos[self._camera_id],
                self.crop_behind_face,
                self.crop_isolated_radius,
            )
        else:
            door_points = points[np.isin(geom_ids[drawn], self._door_geoms)]
        seen = sensing.in_box(points, self._scene_box_low, sensing.SCENE_BOX_HIGH)
        cloud = sensing.farthest_point_sample(door_points, self.num_points, self.np_random)
        scene_cloud = sensing.farthest_point_sample(points[seen], self.scene_num_points, self.np_random)
        return depth, cloud, scene_cloud

    def _floor_left_out(self) -> bool:
        """Whether the clouds' render may leave out the floor that the camera sees: with no depth image in the
        observations and the floor below both clouds' boxes (`_floor_below_boxes`), the clouds are the same
        without it, and cheaper."""
        return not self.obs_depth and self._floor_below_boxes()

    def _floor_below_boxes(self) -> bool:
        """Whether no floor point can be in either cloud: with exact depth, the floor's points (z = 0, within a
        few um) lie below the crop box and the scene box (both above `FLOOR_CLEARANCE`)."""
        return self.depth_noise is None and self.crop_box_low[2] > FLOOR_CLEARANCE

    def _intrinsics(self) -> sensing.Intrinsics:
        return sensing.mujoco_intrinsics(self.model.cam_fovy[self._camera_id], *self.cloud_size)

    def camera_calibration(self) -> tuple[sensing.Intrinsics, np.ndarray]:
        """The clouds' depth camera as a real one is calibrated: intrinsics [px] of the (H, W) = cloud render
        size image (`obs_depth`) and its pose (4, 4) in the base frame, optical frame (x right, y down, z
        forward) to base (what `sensing.deproject` takes)."""
        pose = np.eye(4)
        pose[:3, :3] = sensing.optical_rotation(self.data.cam_xmat[self._camera_id].reshape(3, 3))
        pose[:3, 3] = self.data.cam_xpos[self._camera_id]
        return self._intrinsics(), pose

    def joint_positions(self) -> np.ndarray:
        """(n_joints + 1,) float32: the arm's joints [rad] and the pads' distance [m] (`agent_pos[9]`)."""
        return np.append(self.data.qpos[self._arm_qpos], gripper_width(self.data)).astype(np.float32)

    def _get_renderer(self) -> CameraRenderer:
        if self._renderer is None:
            size = max(*self.cloud_size, *self.image_size, *self.render_size)
            self._renderer = CameraRenderer(self.model, c.CAMERA, size, size)
        return self._renderer

    def privileged_state(self) -> PrivilegedState:
        """Ground truth for the scripted expert and `info` (door angle and poses, this episode's grasp point)."""
        return read_privileged_state(self.model, self.data, self.grasp_point_local)

    def set_door_angle(self, angle: float) -> None:
        """Put the hinge at `angle` [rad] at rest (tests, demos); success is judged at the next step."""
        self.data.qpos[self._hinge_qpos] = angle
        self.data.qvel[self.model.joint(c.HINGE_JOINT).dofadr[0]] = 0.0
        mujoco.mj_forward(self.model, self.data)

    def render(self) -> np.ndarray:
        """The `front` camera's colour image, uint8 (render_height, render_width, 3), rendered once per step
        on the first call (the observation's frame when both sizes agree)."""
        if self._render_frame is None:
            if self._frame is not None and self.render_size == self.image_size:
                self._render_frame = self._frame
            else:
                self._render_frame = self._get_renderer().rgb(self.data, *self.render_size)
        return self._render_frame

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
