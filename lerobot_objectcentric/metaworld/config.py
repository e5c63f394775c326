"""`--env.type=metaworld_pointcloud`: LeRobot's MetaWorld env config with the door world's features and knobs.

Importing this needs no MetaWorld; making envs does (`pip install lerobot_policy_objectcentric[metaworld]`).
"""

import importlib.util
from dataclasses import dataclass, field

import gymnasium as gym
from lerobot.configs import PolicyFeature
from lerobot.envs.configs import EnvConfig, MetaworldEnv, _make_vec_env_cls
from lerobot.utils.constants import ACTION, OBS_IMAGES, OBS_STATE

from lerobot_objectcentric.constants import OBS_POINT_CLOUD, OBS_SCENE_POINT_CLOUD
from lerobot_objectcentric.env_config import pose_env_features
from lerobot_objectcentric.metaworld import tasks

OBS_TYPES = ("full", "clouds", "state")
# What the 10-D target's position is taken relative to when it becomes MetaWorld's delta action
# (`metaworld.env.pose_to_metaworld_action`): MetaWorld's mocap target itself, or the measured hand.
ACTION_REFERENCES = ("mocap", "hand")


def require_metaworld() -> None:
    """Raise an ImportError that says how to install MetaWorld when it is missing."""
    if importlib.util.find_spec("metaworld") is None:
        raise ImportError(
            "--env.type=metaworld_pointcloud needs MetaWorld: pip install 'lerobot_policy_objectcentric[metaworld]' "
            "(metaworld==3.0.0, packaging)."
        )


@EnvConfig.register_subclass("metaworld_pointcloud")
@dataclass
class MetaworldPointcloudEnvConfig(MetaworldEnv):
    """A MetaWorld task with the door world's observations and 10-D pose actions (`metaworld.env`).

    Knobs: `task` (MetaWorld's name, e.g. `drawer-open-v3`; `tasks.TASKS`), `object_xy` [m] and `object_yaw_deg`
    [deg] (unset: MetaWorld's own randomisation, not turned), `placement_noise` (+-2 cm, +-3 deg on the knobs set),
    `start_xyz_noise` [m] / `start_yaw_noise_deg` (hand start), `obs_type` "full" | "clouds" | "state",
    `observation_height` / `observation_width` (images and the depth render of the clouds), `num_points`,
    `scene_num_points`, `render_height` / `render_width` (videos), `episode_length` (<= 500, MetaWorld's limit),
    `action_reference` "mocap" | "hand" (the 10-D target's position becomes MetaWorld's mocap target, or is
    reached from the measured hand; `metaworld.env.MetaworldPointcloudEnv`). Record and evaluate with the same.
    """

    task: str = "door-open-v3"
    fps: int = 80
    episode_length: int = 500
    obs_type: str = "full"
    object_xy: list[float] | None = None
    object_yaw_deg: float | None = None
    placement_noise: bool = False
    start_xyz_noise: list[float] | None = None
    start_yaw_noise_deg: float | None = None  # unset = 0 (the recorder: its own default)
    observation_height: int = 128
    observation_width: int = 128
    num_points: int = 1024
    scene_num_points: int = 1024
    render_height: int = 256
    render_width: int = 256
    action_reference: str = "mocap"
    multitask_eval: bool = False
    features: dict[str, PolicyFeature] = field(default_factory=dict)
    features_map: dict[str, str] = field(
        default_factory=lambda: {
            ACTION: ACTION,
            "agent_pos": OBS_STATE,
            "point_cloud": OBS_POINT_CLOUD,
            "scene_point_cloud": OBS_SCENE_POINT_CLOUD,
            "pixels/front": f"{OBS_IMAGES}.front",
            "pixels/front_depth": f"{OBS_IMAGES}.front_depth",
        }
    )

    def __post_init__(self) -> None:
        # LeRobot's MetaworldEnv.__post_init__ only sets its own 4-D features: replaced, not extended.
        tasks.get_task(self.task)
        tasks.validate_placement(self.task, self.object_xy, self.object_yaw_deg)
        if self.obs_type not in OBS_TYPES:
            raise ValueError(f"obs_type={self.obs_type!r} is unknown; choose one of {OBS_TYPES}.")
        if self.action_reference not in ACTION_REFERENCES:
            raise ValueError(
                f"action_reference={self.action_reference!r} is unknown; choose one of {ACTION_REFERENCES}."
            )
        if not 1 <= self.episode_length <= 500:
            raise ValueError(
                f"episode_length={self.episode_length} must lie in [1, 500] (MetaWorld's limit)."
            )
        if self.fps != 80:
            raise ValueError(f"fps={self.fps}: MetaWorld steps at 80 Hz (frame_skip 5 x 2.5 ms).")
        self.features = pose_env_features(
            self.obs_type,
            self.num_points,
            self.scene_num_points,
            self.observation_height,
            self.observation_width,
        )

    @property
    def gym_kwargs(self) -> dict:
        """Constructor kwargs of `metaworld.env.MetaworldPointcloudEnv`."""
        return {
            "task": self.task,
            "obs_type": self.obs_type,
            "observation_height": self.observation_height,
            "observation_width": self.observation_width,
            "render_height": self.render_height,
            "render_width": self.render_width,
            "num_points": self.num_points,
            "scene_num_points": self.scene_num_points,
            "object_xy": None if self.object_xy is None else tuple(self.object_xy),
            "object_yaw_deg": self.object_yaw_deg,
            "placement_noise": self.placement_noise,
            "start_xyz_noise": tuple(self.start_xyz_noise or (0.0, 0.0, 0.0)),
            "start_yaw_noise_deg": self.start_yaw_noise_deg or 0.0,
            "max_episode_steps": self.episode_length,
            "action_reference": self.action_reference,
            "render_mode": self.render_mode,
        }

    def make_env(self, **overrides) -> gym.Env:
        """One env of this config (kwargs override `gym_kwargs`)."""
        require_metaworld()
        from lerobot_objectcentric.metaworld.env import MetaworldPointcloudEnv

        return MetaworldPointcloudEnv(**{**self.gym_kwargs, **overrides})

    def create_envs(
        self, n_envs: int, use_async_envs: bool = False
    ) -> dict[str, dict[int, gym.vector.VectorEnv]]:
        """LeRobot's `{task: {0: VectorEnv}}` of `n_envs` envs of this one task."""
        require_metaworld()
        env_cls = _make_vec_env_cls(use_async_envs, n_envs)
        return {self.task: {0: env_cls([self.make_env for _ in range(n_envs)])}}
