"""`MetaworldPointcloudEnv`: LeRobot's MetaWorld env with the door world's observations and 10-D pose actions.

Subclasses `lerobot.envs.metaworld.MetaworldEnv` (which imports MetaWorld: import this module only when it is
installed, `lerobot_objectcentric.metaworld.config` checks).
"""

from typing import Any, ClassVar

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces
from lerobot.envs.metaworld import MetaworldEnv

from gym_door import sensing, start_pose
from gym_door.rotations import matrix_to_rot6d
from lerobot_objectcentric.metaworld import tasks
from lerobot_objectcentric.metaworld.camera import CloudCamera

# The same as `metaworld.config`'s: that module makes its envs from this one, so this one does not import it.
OBS_TYPES = ("full", "clouds", "state")
ACTION_REFERENCES = ("mocap", "hand")

MAX_EPISODE_STEPS = 500  # MetaWorld's `max_path_length`: stepping past it raises
GRIPPER_MAX_WIDTH = 0.1  # [m] MetaWorld's normalisation of the claw distance (obs[3] = distance / 0.1)
CLOUD_BOUND = 5.0
# Scene-cloud crop [m], world (= base) frame: the table's working area and the arm above it, table top cut away.
SCENE_BOX_LOW = np.array([-0.6, 0.2, 0.005])
SCENE_BOX_HIGH = np.array([0.6, 1.2, 1.0])
HAND_BODY = "hand"
GRIPPER_ROOT_BODY = "right_hand"  # the wrist and everything on it: the window policy pushes with the wrist
# [m] Shrink of the task's success error (`tasks.success_error`) at which the object counts as moved: the
# gripper's touch then is the contact label. Above the 0.3-5.5 mm the experts' brushes move handle-pull's lever.
CONTACT_ONSET_M = 0.005


class MetaworldPointcloudEnv(MetaworldEnv):
    """A MetaWorld task seen as in the door world: object cloud, scene cloud, 10-D pose state and action.

    Action: float32 (10,) `[x, y, z, rot6d (6), gripper opening]`, the absolute target of the Sawyer's `hand`
    body in the base (= MetaWorld world) frame [m] and the claw distance [m] (0 closed, 0.1 open). It becomes
    MetaWorld's 4-D action: the position delta from `action_origin()` divided by MetaWorld's `action_scale`
    (0.01 m) and clipped to [-1, 1], and the gripper `1 - 2 w / 0.1` clipped to [-1, 1]. The rot6d part is
    ignored: the Sawyer's mocap holds the hand at one orientation, and `agent_pos` reports the measured one.
    With `action_reference="mocap"` (the default) the delta is taken from MetaWorld's mocap target, so the
    target (within 1 cm per step and axis) becomes the mocap target itself; MetaWorld adds each delta to the
    mocap. With "hand" it is taken from the MEASURED hand, which integrates every error of an absolute target
    in the mocap, and where the hand is blocked (pressed into handle-pull's grip, lifting it) the mocap runs
    1.5-2 cm ahead of the hand, state that the recorded targets then do not show (issue 38).

    Observations: `agent_pos` (10,) = hand position, rot6d of the hand's measured rotation, claw distance [m];
    `point_cloud` (num_points, 3) of the task's object only and `scene_point_cloud` (scene_num_points, 3),
    from one depth + segmentation render of a fixed camera (`camera.CLOUD_CAMERA`); with `obs_type="full"`
    also `pixels` {`front`, `front_depth`} uint8 (H, W, 3) of that camera. `"clouds"` renders no colour image,
    `"state"` nothing.

    Success (`info["is_success"]`, sticky within an episode): MetaWorld's own check made in the object's frame
    (`tasks.success_from_part`), so it holds for a turned object; `info["success"]` is MetaWorld's own flag.
    `terminate_on_success` ends the episode there (LeRobot's MetaWorld env does the same).

    Placement: `object_xy` [m] and `object_yaw_deg` [deg] (ranges in `tasks`); unset, MetaWorld draws the
    position over its own range from the reset seed (the standard protocol) and the object is not turned.
    `placement_noise` adds +-2 cm / +-3 deg to the knobs that are set. `start_xyz_noise` [m] (3,) and
    `start_yaw_noise_deg` move the hand's start position by a seeded offset, turned about the object's vertical
    (`gym_door.start_pose`; the hand's orientation cannot turn).

    Contact: `info["contact_point"]` (3,) is where the gripper touches the object when the object starts to move
    (the task's success error has shrunk by `CONTACT_ONSET_M`; the first touch after that if none was seen
    before), carried with the object's part from then on; before that it is the gripper's latest touch (none
    before the first). Not the first touch: MetaWorld's experts brush the object on their way (handle-pull's
    claw grazes the grip up to 11 cm to the side of where it then lifts it, depending on the hand's start), and
    a label there is no consistent place on the object (issue 38).
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 80}

    def __init__(
        self,
        task: str = "door-open-v3",
        obs_type: str = "full",
        observation_height: int = 128,
        observation_width: int = 128,
        render_height: int = 256,
        render_width: int = 256,
        num_points: int = 1024,
        scene_num_points: int = 1024,
        object_xy: tuple[float, float] | None = None,
        object_yaw_deg: float | None = None,
        placement_noise: bool = False,
        start_xyz_noise: tuple[float, float, float] = (0.0, 0.0, 0.0),
        start_yaw_noise_deg: float = 0.0,
        max_episode_steps: int = MAX_EPISODE_STEPS,
        action_reference: str = "mocap",
        terminate_on_success: bool = True,
        render_mode: str | None = "rgb_array",
    ):
        if obs_type not in OBS_TYPES:
            raise ValueError(f"obs_type={obs_type!r} is unknown; choose one of {OBS_TYPES}.")
        if action_reference not in ACTION_REFERENCES:
            raise ValueError(
                f"action_reference={action_reference!r} is unknown; choose one of {ACTION_REFERENCES}."
            )
        if not 1 <= max_episode_steps <= MAX_EPISODE_STEPS:
            raise ValueError(f"max_episode_steps={max_episode_steps} must lie in [1, {MAX_EPISODE_STEPS}].")
        for name, value in [
            ("observation_height", observation_height),
            ("observation_width", observation_width),
            ("render_height", render_height),
            ("render_width", render_width),
            ("num_points", num_points),
            ("scene_num_points", scene_num_points),
        ]:
            if not (isinstance(value, int | np.integer) and value >= 1):
                raise ValueError(f"{name}={value!r} must be a positive integer.")
        self.spec_task = tasks.get_task(task)
        tasks.validate_placement(task, object_xy, object_yaw_deg)
        super().__init__(
            task=task.removeprefix("metaworld-"),
            obs_type="pixels_agent_pos",
            render_mode=render_mode,
            observation_width=observation_width,
            observation_height=observation_height,
            visualization_width=render_width,
            visualization_height=render_height,
        )
        self.obs_type = obs_type
        self.image_size = (observation_height, observation_width)
        self.render_size = (render_height, render_width)
        self.num_points, self.scene_num_points = num_points, scene_num_points
        self.object_xy = None if object_xy is None else tuple(float(v) for v in object_xy)
        self.object_yaw_deg = object_yaw_deg
        self.placement_noise = placement_noise
        self.start_xyz_noise = np.asarray(start_xyz_noise, dtype=np.float64)
        self.start_yaw_noise_deg = float(start_yaw_noise_deg)
        if self.start_xyz_noise.shape != (3,) or np.any(self.start_xyz_noise < 0):
            raise ValueError(f"start_xyz_noise must be three half-widths >= 0 [m], got {start_xyz_noise!r}.")
        if self.start_yaw_noise_deg < 0:
            raise ValueError(f"start_yaw_noise_deg must be >= 0, got {start_yaw_noise_deg!r}.")
        self._max_episode_steps = max_episode_steps
        self.action_reference = action_reference
        self.terminate_on_success = terminate_on_success
        self.observation_space = self._make_observation_space()
        low = np.concatenate([tasks.HAND_LOW, -np.ones(6), [0.0]]).astype(np.float32)
        high = np.concatenate([tasks.HAND_HIGH, np.ones(6), [GRIPPER_MAX_WIDTH]]).astype(np.float32)
        self.action_space = spaces.Box(low, high, dtype=np.float32)
        self._camera: CloudCamera | None = None
        self._raw_obs: np.ndarray | None = None
        self._is_success = False
        self._contact: tuple[int, np.ndarray] | None = None  # (body id, point in that body's frame)
        self._contact_fixed = False  # the object has moved: `_contact` is the touch that moved it
        self._moved = False
        self._initial_error = 0.0
        self._frame: np.ndarray | None = None
        self._render_frame: np.ndarray | None = None

    def _make_observation_space(self) -> spaces.Dict:
        def cloud(n: int) -> spaces.Box:
            return spaces.Box(-CLOUD_BOUND, CLOUD_BOUND, shape=(n, 3), dtype=np.float32)

        low = np.array([-2.0] * 3 + [-1.0] * 6 + [0.0], dtype=np.float32)
        high = np.array([2.0] * 3 + [1.0] * 6 + [GRIPPER_MAX_WIDTH], dtype=np.float32)
        obs: dict[str, spaces.Space] = {"agent_pos": spaces.Box(low, high, dtype=np.float32)}
        if self.obs_type != "state":
            obs["point_cloud"] = cloud(self.num_points)
            obs["scene_point_cloud"] = cloud(self.scene_num_points)
        if self.obs_type == "full":
            image = spaces.Box(0, 255, shape=(*self.image_size, 3), dtype=np.uint8)
            obs["pixels"] = spaces.Dict({"front": image, "front_depth": image})
        return spaces.Dict(obs)

    # --- Set-up -------------------------------------------------------------------------------------------

    def _ensure_env(self) -> None:
        if self._env is not None:
            return
        super()._ensure_env()
        model = self._env.model
        self._root = model.body(self.spec_task.root_body).id
        self._joint = self._joint_id(model)
        self._object_geoms = _subtree_geoms(model, self._root)
        self._gripper_geoms = _subtree_geoms(model, model.body(GRIPPER_ROOT_BODY).id)
        self._hand_init = np.array(self._env.init_config["hand_init_pos"], dtype=np.float64)

    def _joint_id(self, model: mujoco.MjModel) -> int:
        """The object's joint: by name, or (handle-pull's unnamed slide) the one joint under the object's root."""
        if self.spec_task.joint:
            return model.joint(self.spec_task.joint).id
        (joint,) = [j for j in range(model.njnt) if _is_under(model, model.jnt_bodyid[j], self._root)]
        return joint

    # --- Episode ------------------------------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        self._ensure_env()
        gym.Env.reset(self, seed=seed)
        env = self._env
        if seed is not None:
            env.seed(seed)
        xy, yaw = self._draw_placement()
        if xy is None:  # MetaWorld's own draw from its seeded generator (the standard protocol)
            env._freeze_rand_vec, env.seeded_rand_vec = False, True
        else:
            env._freeze_rand_vec = True
            env._last_rand_vec = np.array([*xy, self.spec_task.object_z])
        env.model.body_quat[self._root] = [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]
        env.hand_init_pos = self._start_position(xy, yaw)
        raw, _ = env.reset()
        # MetaWorld's reset reads the object before its new placement reaches the kinematics: recompute it.
        mujoco.mj_forward(env.model, env.data)
        current = env._get_curr_obs_combined_no_goal()
        env._prev_obs = current.copy()
        self._raw_obs = np.concatenate([current, current, raw[36:]])
        self._is_success = False
        self._contact, self._contact_fixed, self._moved = None, False, False
        self._initial_error = self.success_error()
        obs, info = self._observe(mw_success=False)
        return obs, info

    def _draw_placement(self) -> tuple[np.ndarray | None, float]:
        """The object's (x, y) [m] (None: MetaWorld draws it) and yaw [rad] of this episode."""
        xy = None if self.object_xy is None else np.asarray(self.object_xy)
        yaw_deg = self.object_yaw_deg
        if self.placement_noise:
            if xy is not None:
                xy = xy + self.np_random.uniform(-1.0, 1.0, size=2) * tasks.PLACEMENT_XY_NOISE
            if yaw_deg is not None:
                yaw_deg = yaw_deg + self.np_random.uniform(-1.0, 1.0) * tasks.PLACEMENT_YAW_NOISE_DEG
        return xy, float(np.deg2rad(yaw_deg or 0.0))

    def _start_position(self, xy: np.ndarray | None, yaw: float) -> np.ndarray:
        """MetaWorld's hand start, or with start noise a seeded position around it, inside the hand's box."""
        if not (self.start_xyz_noise.any() or self.start_yaw_noise_deg > 0):
            return self._hand_init.copy()
        pivot = np.asarray(self.spec_task.centre_xy if xy is None else xy)
        offset, turn = start_pose.sample_start_offset(
            self.np_random, self.start_xyz_noise, self.start_yaw_noise_deg
        )
        position, _ = start_pose.start_pose(self._hand_init, np.eye(3), pivot, offset, turn)
        return np.clip(position, tasks.HAND_LOW, tasks.HAND_HIGH)

    def step(self, action: np.ndarray):
        action = np.asarray(action, dtype=np.float64)
        if action.shape != (10,):
            raise ValueError(f"action must have shape (10,) [xyz, rot6d, gripper], got {action.shape}.")
        if not np.all(np.isfinite(action)):
            raise ValueError(f"action must be finite, got {action.tolist()}.")
        env = self._env
        raw, reward, _, _, mw_info = env.step(
            pose_to_metaworld_action(action, self.action_origin(), env.action_scale)
        )
        self._raw_obs = raw
        self._record_contact()
        obs, info = self._observe(mw_success=bool(mw_info.get("success", 0.0)))
        terminated = self.terminate_on_success and self._is_success
        truncated = env.curr_path_length >= self._max_episode_steps
        return obs, float(reward), terminated, truncated, info

    def metaworld_target(self, metaworld_action: np.ndarray) -> np.ndarray:
        """The 10-D target that this env turns into MetaWorld's 4-D `metaworld_action` now (the recorder's)."""
        return metaworld_action_to_pose(
            metaworld_action, self.action_origin(), self.agent_pos()[3:9], self._env.action_scale
        )

    def action_origin(self) -> np.ndarray:
        """(3,) [m] what the 10-D target's position is reached from (`action_reference`): the measured hand,
        or MetaWorld's mocap target."""
        if self.action_reference == "mocap":
            return self._env.data.mocap_pos[0].copy()
        return self.hand_position()

    # --- State --------------------------------------------------------------------------------------------

    @property
    def raw_observation(self) -> np.ndarray:
        """MetaWorld's own 39-D observation of the current step (what its scripted policies read)."""
        return self._raw_obs

    def hand_position(self) -> np.ndarray:
        """The measured position (3,) [m] of the `hand` body, MetaWorld's obs[:3]."""
        return self._env.data.body(HAND_BODY).xpos.copy()

    def agent_pos(self) -> np.ndarray:
        data = self._env.data
        rotation = data.body(HAND_BODY).xmat.reshape(3, 3)
        width = GRIPPER_MAX_WIDTH * float(self._raw_obs[3])
        return np.concatenate([self.hand_position(), matrix_to_rot6d(rotation), [width]]).astype(np.float32)

    def object_joint(self) -> float:
        """The object's joint position [rad or m]."""
        return float(self._env.data.qpos[self._env.model.jnt_qposadr[self._joint]])

    def joint_success(self) -> bool:
        """MetaWorld's success check made in the object's frame (`tasks.success_from_part`)."""
        return self.success_error() <= self.spec_task.radius

    def success_error(self) -> float:
        """The distance [m] that MetaWorld's success check compares with its radius (`tasks.success_error`)."""
        data, spec = self._env.data, self.spec_task
        kind, name = spec.part
        part = (
            {"geom": data.geom, "site": data.site}[kind](name).xpos
            if kind != "body"
            else data.body(name).xpos
        )
        return tasks.success_error(
            spec, part, data.xpos[self._root], data.xmat[self._root].reshape(3, 3), self._env._target_pos
        )

    def object_body_poses(self) -> tuple[np.ndarray, np.ndarray]:
        """Positions (nbody, 3) and rotations (nbody, 3, 3) of every body (to carry a contact point, `contact_point`)."""
        data = self._env.data
        return data.xpos.copy(), data.xmat.reshape(-1, 3, 3).copy()

    @property
    def contact(self) -> tuple[int, np.ndarray] | None:
        """(body id, point (3,) in that body's frame [m]) of the episode's contact label: the gripper's touch
        when the object started to move (`contact_fixed`), before that its latest touch; None before any."""
        return self._contact

    @property
    def contact_fixed(self) -> bool:
        """Whether the object has moved (success error shrunk by `CONTACT_ONSET_M`): `contact` is final."""
        return self._contact_fixed

    def _record_contact(self) -> None:
        """Keep the latest gripper-object touch until the object starts to move, then keep that one."""
        if self._contact_fixed:
            return
        touch = self._gripper_object_touch()
        if touch is not None:
            self._contact = touch
        # Contacts are read at the end of a control step only: when the object moved without one there (the
        # drawer's handle slips out of the fingers between the physics substeps), the next touch is the label.
        self._moved |= self._initial_error - self.success_error() >= CONTACT_ONSET_M
        self._contact_fixed = self._moved and self._contact is not None

    def _gripper_object_touch(self) -> tuple[int, np.ndarray] | None:
        """(body id, point in that body's frame) of the first gripper-object contact of this step, or None."""
        data = self._env.data
        pairs = data.contact.geom[: data.ncon]
        if len(pairs) == 0:
            return None
        gripper = np.isin(pairs, self._gripper_geoms)
        obj = np.isin(pairs, self._object_geoms)
        hits = np.flatnonzero((gripper[:, 0] & obj[:, 1]) | (gripper[:, 1] & obj[:, 0]))
        if len(hits) == 0:
            return None
        first = hits[0]
        geom = pairs[first, 1] if obj[first, 1] else pairs[first, 0]
        body = int(self._env.model.geom_bodyid[geom])
        point = data.contact.pos[first]
        return body, data.xmat[body].reshape(3, 3).T @ (point - data.xpos[body])

    def contact_point(self) -> np.ndarray:
        """The contact label's point (`contact`) carried with its body, world frame (3,); NaN before any touch."""
        if self._contact is None:
            return np.full(3, np.nan)
        body, local = self._contact
        data = self._env.data
        return data.xpos[body] + data.xmat[body].reshape(3, 3) @ local

    # --- Observation --------------------------------------------------------------------------------------

    def _observe(self, mw_success: bool) -> tuple[dict[str, Any], dict[str, Any]]:
        self._is_success |= self.joint_success()
        self._frame = self._render_frame = None
        obs: dict[str, Any] = {"agent_pos": self.agent_pos()}
        info: dict[str, Any] = {
            "is_success": self._is_success,
            "success": mw_success,
            "object_joint": self.object_joint(),
            "task": self.task,
        }
        if self._contact is not None:
            info["contact_point"] = self.contact_point().astype(np.float32)
        if self.obs_type != "state":
            depth, cloud, scene_cloud = self._sense()
            obs["point_cloud"], obs["scene_point_cloud"] = cloud, scene_cloud
            if self.obs_type == "full":
                self._frame = self._get_camera().rgb(self._env.data, *self.image_size)
                obs["pixels"] = {"front": self._frame, "front_depth": sensing.encode_depth(depth)}
        return obs, info

    def _sense(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Depth [m] and the object and scene clouds (float32) of one depth + segmentation render."""
        camera = self._get_camera()
        depth, geom_ids = camera.depth_and_geoms(self._env.data, *self.image_size)
        drawn = geom_ids >= 0
        points = sensing.depth_to_points(depth, camera.fovy, camera.position, camera.rotation, mask=drawn)
        on_object = np.isin(geom_ids[drawn], self._object_geoms)
        seen = sensing.in_box(points, SCENE_BOX_LOW, SCENE_BOX_HIGH)
        cloud = sensing.farthest_point_sample(points[on_object], self.num_points, self.np_random)
        scene_cloud = sensing.farthest_point_sample(points[seen], self.scene_num_points, self.np_random)
        return depth, cloud, scene_cloud

    def _get_camera(self) -> CloudCamera:
        if self._camera is None:
            self._camera = CloudCamera(self._env.model)
        return self._camera

    def render(self) -> np.ndarray:
        """The cloud camera's colour image, uint8 (render_height, render_width, 3), once per step."""
        self._ensure_env()
        if self._render_frame is None:
            if self._frame is not None and self.render_size == self.image_size:
                self._render_frame = self._frame
            else:
                self._render_frame = self._get_camera().rgb(self._env.data, *self.render_size)
        return self._render_frame

    def close(self) -> None:
        if self._camera is not None:
            self._camera.close()
            self._camera = None
        super().close()


def pose_to_metaworld_action(
    action: np.ndarray, hand_position: np.ndarray, action_scale: float
) -> np.ndarray:
    """10-D absolute pose target -> MetaWorld's 4-D action (position delta from the measured hand, gripper).

    Returns float32 (4,): `clip((target - hand) / action_scale, -1, 1)` and `clip(1 - 2 w / 0.1, -1, 1)`
    (+1 closes the claws). The rot6d part is not used (the mocap holds the hand's orientation).
    """
    delta = np.clip((np.asarray(action[:3]) - hand_position) / action_scale, -1.0, 1.0)
    grip = np.clip(1.0 - 2.0 * float(action[9]) / GRIPPER_MAX_WIDTH, -1.0, 1.0)
    return np.append(delta, grip).astype(np.float32)


def metaworld_action_to_pose(
    action: np.ndarray, hand_position: np.ndarray, hand_rot6d: np.ndarray, action_scale: float
) -> np.ndarray:
    """MetaWorld's 4-D action -> the 10-D target that `pose_to_metaworld_action` turns back into it.

    Target = measured hand + clipped delta x action_scale, orientation = the measured one, opening
    `0.1 (1 - g) / 2` from the clipped gripper command g. Returns float32 (10,).
    """
    action = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
    position = hand_position + action[:3] * action_scale
    width = GRIPPER_MAX_WIDTH * (1.0 - action[3]) / 2.0
    return np.concatenate([position, hand_rot6d, [width]]).astype(np.float32)


def _is_under(model: mujoco.MjModel, body: int, root: int) -> bool:
    while body > 0:
        if body == root:
            return True
        body = model.body_parentid[body]
    return False


def _subtree_geoms(model: mujoco.MjModel, root: int) -> np.ndarray:
    return np.array(
        [g for g in range(model.ngeom) if _is_under(model, model.geom_bodyid[g], root)], dtype=np.int64
    )
