"""The `metaworld_pointcloud` recording backend of `lerobot-door-record`: MetaWorld's own scripted policies.

The scripted policy (`metaworld.policies`, LeRobot's `TASK_POLICY_MAPPING`; for handle-pull-v3 our smooth
subclass of it, `experts.SmoothHandlePullV3Policy`) reads MetaWorld's 39-D observation and acts in its 4-D
action space; each frame records the 10-D target that the env's action mapping turns back
into the same 4-D action (`env.metaworld_action_to_pose`). Recorder defaults: the object at one training
placement (the centre of MetaWorld's range, +-2 cm / +-3 deg noise) and a varied hand start. Episodes end a few
steps after success (`HOLD_STEPS`); only successful ones are kept.
"""

import gymnasium as gym
import numpy as np
from lerobot.utils.constants import ACTION, OBS_IMAGES, OBS_STATE

from gym_door import sensing
from lerobot_objectcentric.constants import OBS_CONTACT_LABEL, OBS_POINT_CLOUD, OBS_SCENE_POINT_CLOUD
from lerobot_objectcentric.env_config import POSE_DIM
from lerobot_objectcentric.metaworld import tasks
from lerobot_objectcentric.metaworld.config import MetaworldPointcloudEnvConfig

POSE_NAMES = ["x", "y", "z", "r6d_0", "r6d_1", "r6d_2", "r6d_3", "r6d_4", "r6d_5", "gripper_width"]
SEED_KEY = "episode_seed"
HOLD_STEPS = 10  # control steps recorded after the first success (the policy also learns to stop there)
# Hand start noise of the recorder [m] and [deg]: the start relative to the object that MetaWorld's range and
# turns of +-20 deg give (`gym_door.start_pose`: moved about the object's vertical).
RECORD_START_XYZ_NOISE = (0.1, 0.05, 0.03)
RECORD_START_YAW_NOISE_DEG = 20.0


def features(cfg: MetaworldPointcloudEnvConfig, use_videos: bool = True) -> dict[str, dict]:
    """The LeRobotDataset features of a MetaWorld recording (the door recording's layout)."""
    image = {
        "dtype": "video" if use_videos else "image",
        "shape": (cfg.observation_height, cfg.observation_width, 3),
        "names": ["height", "width", "channels"],
    }
    out = {
        OBS_STATE: {"dtype": "float32", "shape": (POSE_DIM,), "names": POSE_NAMES},
        OBS_POINT_CLOUD: {"dtype": "float32", "shape": (cfg.num_points, 3), "names": None},
        OBS_SCENE_POINT_CLOUD: {"dtype": "float32", "shape": (cfg.scene_num_points, 3), "names": None},
        OBS_CONTACT_LABEL: {"dtype": "float32", "shape": (cfg.num_points,), "names": None},
        ACTION: {"dtype": "float32", "shape": (POSE_DIM,), "names": POSE_NAMES},
        # Privileged simulator state: no `observation.` prefix, so no LeRobot policy consumes it.
        "object_joint": {"dtype": "float32", "shape": (1,), "names": None},
        SEED_KEY: {"dtype": "int64", "shape": (1,), "names": None},
    }
    if cfg.obs_type == "full":
        out[f"{OBS_IMAGES}.front"] = image
        out[f"{OBS_IMAGES}.front_depth"] = dict(image)
    return out


def apply_record_defaults(cfg: MetaworldPointcloudEnvConfig) -> None:
    """One training placement with noise and a varied hand start, for the knobs the user left unset."""
    spec = tasks.get_task(cfg.task)
    if cfg.object_xy is None:
        cfg.object_xy = list(spec.centre_xy)
        cfg.placement_noise = True
    if cfg.object_yaw_deg is None:
        cfg.object_yaw_deg = 0.0
    if cfg.start_xyz_noise is None:
        cfg.start_xyz_noise = list(RECORD_START_XYZ_NOISE)
    if cfg.start_yaw_noise_deg is None:
        cfg.start_yaw_noise_deg = RECORD_START_YAW_NOISE_DEG


def make_env(cfg: MetaworldPointcloudEnvConfig) -> gym.Env:
    """The env one worker records all its episodes in (no termination: `simulate_episode` ends them)."""
    return cfg.make_env(terminate_on_success=False)


def task(cfg: MetaworldPointcloudEnvConfig) -> str:
    from lerobot.envs.metaworld import TASK_DESCRIPTIONS

    return TASK_DESCRIPTIONS[cfg.task.removeprefix("metaworld-")]


def simulate_episode(env: gym.Env, seed: int) -> tuple[int, list[dict] | None]:
    """Run the scripted policy (`experts.expert_policy`) for one episode; return its frames, or None when it
    failed.

    Contact labels: the cloud's points within `sensing.CONTACT_RADIUS` of where the gripper touched the object
    when it started to move (`env.contact`), that point carried with its body to every frame (also the frames
    before the touch). An episode that succeeds without a touch is dropped (no contact to label).
    """
    from lerobot_objectcentric.metaworld import experts  # imports MetaWorld

    env = env.unwrapped
    obs, info = env.reset(seed=seed)
    policy = experts.expert_policy(env)
    steps, success_at = [], None
    for t in range(env._max_episode_steps):
        raw_action = policy.get_action(env.raw_observation)
        action = env.metaworld_target(raw_action)
        steps.append((obs, env.object_body_poses(), action, env.object_joint()))
        obs, _, _, truncated, info = env.step(action)
        if success_at is None and info["is_success"]:
            success_at = t
        if truncated or (success_at is not None and t >= success_at + HOLD_STEPS):
            break
    if success_at is None or env.contact is None:
        return seed, None
    body, local = env.contact
    frames = []
    for obs_t, (positions, rotations), action, joint in steps:
        point = positions[body] + rotations[body] @ local
        frame = {
            OBS_STATE: obs_t["agent_pos"],
            OBS_POINT_CLOUD: obs_t["point_cloud"],
            OBS_SCENE_POINT_CLOUD: obs_t["scene_point_cloud"],
            OBS_CONTACT_LABEL: sensing.contact_label(obs_t["point_cloud"], point),
            ACTION: action,
            "object_joint": np.array([joint], dtype=np.float32),
            SEED_KEY: np.array([seed], dtype=np.int64),
        }
        if "pixels" in obs_t:
            frame[f"{OBS_IMAGES}.front"] = obs_t["pixels"]["front"]
            frame[f"{OBS_IMAGES}.front_depth"] = obs_t["pixels"]["front_depth"]
        frames.append(frame)
    return seed, frames


def robot_type(cfg: MetaworldPointcloudEnvConfig) -> str:
    return "sawyer"
