"""The scripted expert opens the door on every variation, with contract-format actions."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np
import pytest

from gym_door.constants import EPISODE_STEPS, GRIPPER_MAX_WIDTH
from gym_door.env import DoorEnv
from gym_door.expert import APPROACH_TIME, CLOSE_TIME, DESCEND_TIME, DoorExpert
from gym_door.robots import ROBOTS
from gym_door.rotations import rot6d_to_matrix

ARMS = sorted(ROBOTS)


def run_expert(env: DoorEnv, seed: int) -> tuple[bool, list[np.ndarray], list[dict]]:
    """Run one episode until success (or the time limit); return success, actions and infos."""
    env.reset(seed=seed)
    expert = DoorExpert(env.fps)
    expert.reset(env.privileged_state())
    actions, infos = [], []
    for _ in range(EPISODE_STEPS):
        actions.append(expert.act(env.privileged_state()))
        *_, info = env.step(actions[-1])
        infos.append(info)
        if info["is_success"]:
            return True, actions, infos
    return False, actions, infos


@pytest.mark.parametrize("robot", ARMS)
@pytest.mark.parametrize("variation", [1, 2, 3, 4])
@pytest.mark.parametrize("seed", [0, 1])
def test_expert_opens_the_door(variation, seed, robot):
    env = DoorEnv(variation=variation, obs_type="state", robot=robot)
    success, _, infos = run_expert(env, seed)
    assert success, (
        f"{robot}, variation {variation}, seed {seed}: door reached {np.rad2deg(infos[-1]['door_angle']):.1f} deg"
    )
    assert not any(info["ik_clamped"] for info in infos)


@pytest.mark.parametrize("robot", ARMS)
def test_expert_succeeds_at_20_hz(robot):
    env = DoorEnv(variation=4, fps=20, obs_type="state", robot=robot)
    assert run_expert(env, seed=3)[0]


def test_expert_actions_follow_the_contract():
    env = DoorEnv(obs_type="state")
    _, actions, _ = run_expert(env, seed=0)
    for action in actions:
        assert action.shape == (10,) and action.dtype == np.float32
        rotation = rot6d_to_matrix(action[3:9])
        np.testing.assert_allclose(rotation[:, :2].T.ravel(), action[3:9], atol=1e-6)
        assert 0.0 <= action[9] <= GRIPPER_MAX_WIDTH


@pytest.mark.parametrize("robot", ARMS)
def test_expert_closes_on_the_episode_grasp_point(robot):
    env = DoorEnv(obs_type="state", robot=robot)
    env.reset(seed=4)
    expert = DoorExpert(env.fps)
    expert.reset(env.privileged_state())
    np.testing.assert_array_equal(expert.grasp_point_local, env.grasp_point_local)
    closed_at = round((APPROACH_TIME + DESCEND_TIME + CLOSE_TIME) * env.fps)
    for _ in range(closed_at):
        obs, *_, info = env.step(expert.act(env.privileged_state()))
    assert obs["agent_pos"][9] < 0.03  # fingers on the 24 mm bar
    assert np.linalg.norm(obs["agent_pos"][:3] - info["grasp_point"]) < 0.015


def test_expert_needs_reset():
    env = DoorEnv(obs_type="state")
    env.reset(seed=0)
    with pytest.raises(RuntimeError, match="reset"):
        DoorExpert(env.fps).act(env.privileged_state())
