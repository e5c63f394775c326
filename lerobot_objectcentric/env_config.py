"""`--env.type=door`: LeRobot's view of the `gym_door` environment."""

import functools
from dataclasses import dataclass, field

import gymnasium as gym
from gymnasium.vector import AutoresetMode
from lerobot.configs import FeatureType, PolicyFeature
from lerobot.envs.configs import EnvConfig
from lerobot.utils.constants import ACTION, OBS_IMAGES, OBS_STATE

from lerobot_objectcentric.constants import OBS_CONTACT_LABEL, OBS_POINT_CLOUD, OBS_SCENE_POINT_CLOUD
from lerobot_objectcentric.worker_start import fork_is_safe

# Observations of the `objectcentric_depth_to_cloud` step's inputs (`obs_joint_positions`, `obs_depth`).
OBS_JOINT_POSITIONS = "observation.joint_positions"
OBS_DEPTH = "observation.depth"
POSE_DIM = 10  # position (3) + rotation 6-D (6) + gripper width (1)
START_METHODS = ("auto", "fork", "forkserver")


@dataclass
class DoorSceneConfig:
    """The knobs of `gym_door/OpenDoor-v0`, shared by `--env.type=door` and `lerobot-door-record`.

    Placement: `variation` picks one of the four named door placements (1 = training placement); any of
    `door_xy` (where the closed door's handle is, top-down, base frame [m]), `door_yaw_deg` [deg],
    `door_scale`, `camera_xyz` [m], `camera_lookat` [m] given overrides that part of the placement.
    Ranges are those of `gym_door.variations`; a value outside gets a ValueError naming the knob.
    `placement_noise` adds the per-episode noise (+-2 cm, +-3 deg).
    Start pose: `start_xyz_noise` [m] (3 half-widths) and `start_yaw_noise_deg` [deg] draw a seeded gripper
    start pose per episode, the home pose as seen from a door moved by up to these and turned about its
    handle (`gym_door.start_pose`); unset (None) means 0 here, the evaluation protocol: start at home.
    `lerobot-door-record` resolves unset ones to the ranges that cover every door placement of the knob
    ranges (`record.apply_door_record_defaults`), so `--env.type=door` keeps the recorder's defaults.
    Arm: `robot` "panda" (Franka Panda) or "ur5e" (UR5e), both with the Robotiq 2F-85 (`gym_door.robots`);
    the same task, action and `agent_pos` on either, which starts at the same gripper pose.
    Sensing: `obs_type` "full" (clouds and camera images), "clouds" (no colour render: faster, for the
    point-cloud policies) or "state"; `cloud_render_scale` renders the depth deprojected into the clouds
    this many times larger than the images. `obs_contact_label` adds the ground-truth contact label to the
    observations (oracle ablation only).
    Door cloud: `cloud_source` "crop" (the default, as a real robot senses it: the
    depth inside the crop box `crop_box_low` / `crop_box_high` [m, base frame; unset: the default that holds the
    door of every knob setting], the arm removed by its self-filter with `self_filter_margin` [m], and what lies
    more than `crop_behind_face` [m] behind the door's face as the camera sees it, null: nothing, and the
    points with no other within `crop_isolated_radius` [m], null: none) or "mask" (the renderer's segmentation,
    which no real camera has: the noiseless cloud of the paper's comparison); `depth_noise` "realsense_d435"
    (the default: a stereo RGB-D camera's errors and holes on the depth of both clouds and the depth image;
    `gym_door.depth_noise`) or "none". `obs_joint_positions` adds the arm's joints and pad
    distance, `obs_depth` the metric depth image the clouds come from (the `objectcentric_depth_to_cloud`
    step's inputs).
    Rendering: `render_height` x `render_width` [px] is the size of `render()`'s image, i.e. of
    `lerobot-eval`'s videos (large enough to see the grasp); it is rendered only when asked for, so the
    observation images (`observation_height` x `observation_width`) and their cost do not change.
    """

    fps: int = 10
    episode_length: int = 180
    # Placement
    variation: int = 1
    door_xy: list[float] | None = None
    door_yaw_deg: float | None = None
    door_scale: float = 1.0
    camera_xyz: list[float] | None = None
    camera_lookat: list[float] | None = None
    robot: str = "panda"
    placement_noise: bool = True
    # Start pose
    start_xyz_noise: list[float] | None = None
    start_yaw_noise_deg: float | None = None
    # Sensing
    obs_type: str = "full"
    observation_height: int = 128
    observation_width: int = 128
    cloud_render_scale: int = 1
    num_points: int = 1024
    scene_num_points: int = 1024
    obs_contact_label: bool = False
    cloud_source: str = "crop"
    depth_noise: str = "realsense_d435"
    crop_box_low: list[float] | None = None
    crop_box_high: list[float] | None = None
    self_filter_margin: float = 0.02
    crop_behind_face: float | None = 0.04
    crop_isolated_radius: float | None = 0.10
    obs_joint_positions: bool = False
    obs_depth: bool = False
    # Rendering (videos)
    render_height: int = 384
    render_width: int = 384

    def __post_init__(self) -> None:
        from gym_door import depth_noise, robots, self_filter, sensing, variations

        robots.get_robot(self.robot)
        sensing.validate_cloud_source(self.cloud_source)
        depth_noise.get_depth_noise(self.depth_noise)
        sensing.validate_box(
            self.crop_box_low or tuple(sensing.CROP_BOX_LOW),
            self.crop_box_high or tuple(sensing.CROP_BOX_HIGH),
        )
        self_filter.validate_margin(self.self_filter_margin)
        sensing.validate_behind_face(self.crop_behind_face)
        sensing.validate_isolated_radius(self.crop_isolated_radius)
        variations.validate_fps(self.fps)
        variations.resolve_placement(self.variation, self.door_xy, self.door_yaw_deg)
        variations.validate_door_scale(self.door_scale)
        variations.validate_start_noise(
            self.start_xyz_noise or (0.0, 0.0, 0.0), self.start_yaw_noise_deg or 0.0
        )
        variations.validate_camera(
            self.camera_xyz or variations.DEFAULT_CAMERA_XYZ,
            self.camera_lookat or variations.DEFAULT_CAMERA_LOOKAT,
        )
        if self.episode_length < 1:
            raise ValueError(f"episode_length must be >= 1, got {self.episode_length}")
        for name in ("render_height", "render_width"):
            # 640 px: the offscreen buffer of gym_door's scene (`assets/door.xml`).
            if not 1 <= getattr(self, name) <= 640:
                raise ValueError(f"{name} must be between 1 and 640 px, got {getattr(self, name)}")

    def scene_kwargs(self) -> dict:
        """Constructor kwargs of `gym_door.env.DoorEnv` (the time limit is added by `gym.make`)."""
        kwargs = {
            "variation": self.variation,
            "door_xy": None if self.door_xy is None else tuple(self.door_xy),
            "door_yaw_deg": self.door_yaw_deg,
            "door_scale": self.door_scale,
            "robot": self.robot,
            "placement_noise": self.placement_noise,
            "start_xyz_noise": tuple(self.start_xyz_noise or (0.0, 0.0, 0.0)),
            "start_yaw_noise_deg": self.start_yaw_noise_deg or 0.0,
            "fps": self.fps,
            "obs_type": self.obs_type,
            "observation_height": self.observation_height,
            "observation_width": self.observation_width,
            "render_height": self.render_height,
            "render_width": self.render_width,
            "cloud_render_scale": self.cloud_render_scale,
            "num_points": self.num_points,
            "scene_num_points": self.scene_num_points,
            "obs_contact_label": self.obs_contact_label,
            "cloud_source": self.cloud_source,
            "depth_noise": self.depth_noise,
            "self_filter_margin": self.self_filter_margin,
            "crop_behind_face": self.crop_behind_face,
            "crop_isolated_radius": self.crop_isolated_radius,
            "obs_joint_positions": self.obs_joint_positions,
            "obs_depth": self.obs_depth,
        }
        # Unset camera knobs keep the env's default camera; unset crop corners its default box.
        for name in ("crop_box_low", "crop_box_high"):
            if getattr(self, name) is not None:
                kwargs[name] = tuple(getattr(self, name))
        if self.camera_xyz is not None:
            kwargs["camera_xyz"] = tuple(self.camera_xyz)
        if self.camera_lookat is not None:
            kwargs["camera_lookat"] = tuple(self.camera_lookat)
        return kwargs


def pose_env_features(
    obs_type: str, num_points: int, scene_num_points: int, height: int, width: int
) -> dict[str, PolicyFeature]:
    """The env features shared by the pose-action envs (`door`, `metaworld_pointcloud`): the 10-D action and
    `agent_pos`, with `obs_type` "clouds" or "full" the object and scene clouds, with "full" the two images."""
    features = {
        ACTION: PolicyFeature(type=FeatureType.ACTION, shape=(POSE_DIM,)),
        "agent_pos": PolicyFeature(type=FeatureType.STATE, shape=(POSE_DIM,)),
    }
    if obs_type != "state":
        features["point_cloud"] = PolicyFeature(type=FeatureType.STATE, shape=(num_points, 3))
        features["scene_point_cloud"] = PolicyFeature(type=FeatureType.STATE, shape=(scene_num_points, 3))
    if obs_type == "full":
        image = (height, width, 3)
        features["pixels/front"] = PolicyFeature(type=FeatureType.VISUAL, shape=image)
        features["pixels/front_depth"] = PolicyFeature(type=FeatureType.VISUAL, shape=image)
    return features


@EnvConfig.register_subclass("door")
@dataclass
class DoorEnv(DoorSceneConfig, EnvConfig):
    """A Panda or UR5e opening a hinged door (`gym_door/OpenDoor-v0`); see `DoorSceneConfig` for the knobs.

    `start_method` starts the workers of parallel envs (`lerobot-eval --eval.batch_size>1`): "fork" copies
    this process, which has imported LeRobot already; LeRobot's "forkserver" first imports the `lerobot-eval`
    script in a new process (`lerobot_objectcentric.worker_start`). "auto" (the default) forks where
    `fork_is_safe()`, else uses the forkserver.
    """

    task: str | None = "OpenDoor-v0"
    fps: int = 10
    render_mode: str = "rgb_array"
    start_method: str = "auto"
    features: dict[str, PolicyFeature] = field(default_factory=dict)
    features_map: dict[str, str] = field(
        default_factory=lambda: {
            ACTION: ACTION,
            "agent_pos": OBS_STATE,
            "point_cloud": OBS_POINT_CLOUD,
            "scene_point_cloud": OBS_SCENE_POINT_CLOUD,
            "contact_label": OBS_CONTACT_LABEL,
            "pixels/front": f"{OBS_IMAGES}.front",
            "pixels/front_depth": f"{OBS_IMAGES}.front_depth",
            "joint_positions": OBS_JOINT_POSITIONS,
            "depth": OBS_DEPTH,
        }
    )

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.start_method not in START_METHODS:
            raise ValueError(f"start_method={self.start_method!r} is unknown; choose one of {START_METHODS}.")
        self.features = pose_env_features(
            self.obs_type,
            self.num_points,
            self.scene_num_points,
            self.observation_height,
            self.observation_width,
        )
        if self.obs_contact_label:
            self.features["contact_label"] = PolicyFeature(type=FeatureType.STATE, shape=(self.num_points,))
        if self.obs_joint_positions:
            from gym_door.robots import get_robot

            n_joints = len(get_robot(self.robot).joints) + 1  # and the pad distance
            self.features["joint_positions"] = PolicyFeature(type=FeatureType.STATE, shape=(n_joints,))
        if self.obs_depth and self.obs_type != "state":
            size = (
                self.observation_height * self.cloud_render_scale,
                self.observation_width * self.cloud_render_scale,
            )
            self.features["depth"] = PolicyFeature(type=FeatureType.STATE, shape=size)

    def resolved_start_method(self) -> str:
        """`start_method`, with "auto" decided for this process as it is now: "fork" or "forkserver"."""
        if self.start_method == "auto":
            return "fork" if fork_is_safe() else "forkserver"
        return self.start_method

    def create_envs(
        self, n_envs: int, use_async_envs: bool = False
    ) -> dict[str, dict[int, gym.vector.VectorEnv]]:
        """LeRobot's `{"door": {0: VectorEnv}}`; an AsyncVectorEnv's workers are forked when
        `resolved_start_method()` says so, else LeRobot makes them."""
        if not (use_async_envs and n_envs > 1) or self.resolved_start_method() == "forkserver":
            return super().create_envs(n_envs, use_async_envs)
        # Forked workers inherit the gym registry (`__post_init__` imported gym_door), so nothing is pickled.
        make_one = functools.partial(
            gym.make, self.gym_id, disable_env_checker=self.disable_env_checker, **self.gym_kwargs
        )
        envs = gym.vector.AsyncVectorEnv(
            [make_one] * n_envs, autoreset_mode=AutoresetMode.SAME_STEP, context="fork"
        )
        return {self.type: {0: envs}}

    @property
    def gym_kwargs(self) -> dict:
        return {
            **self.scene_kwargs(),
            "render_mode": self.render_mode,
            "max_episode_steps": self.episode_length,
        }
