"""Parallel door envs (`--env.type=door`, `create_envs`): how their workers start, and that it changes nothing."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import multiprocessing.context
import pickle
import subprocess
import sys
import textwrap
import types

import gymnasium as gym
import numpy as np
import pytest

from gym_door import rendering
from lerobot_objectcentric.env_config import DoorEnv


def test_start_method_is_validated():
    with pytest.raises(ValueError, match=r"start_method='spawn' is unknown"):
        DoorEnv(start_method="spawn")


def test_auto_forks_only_before_a_gl_or_cuda_context(monkeypatch):
    config = DoorEnv()
    monkeypatch.setattr(rendering, "_gl_contexts_made", 0)
    monkeypatch.setitem(sys.modules, "torch", None)  # torch not imported: no CUDA context
    assert config.resolved_start_method() == "fork"
    assert DoorEnv(start_method="forkserver").resolved_start_method() == "forkserver"

    cuda = types.SimpleNamespace(cuda=types.SimpleNamespace(is_initialized=lambda: True))
    monkeypatch.setitem(sys.modules, "torch", cuda)
    assert config.resolved_start_method() == "forkserver"
    monkeypatch.setitem(sys.modules, "torch", None)

    monkeypatch.setattr(rendering, "_gl_contexts_made", 1)
    assert config.resolved_start_method() == "forkserver"
    assert DoorEnv(start_method="fork").resolved_start_method() == "fork"  # asked for explicitly

    monkeypatch.setattr(rendering, "_gl_contexts_made", 0)
    monkeypatch.setattr(sys, "platform", "darwin")
    assert config.resolved_start_method() == "forkserver"


def test_a_camera_renderer_marks_the_process():
    from gym_door.env import DoorEnv as GymDoorEnv

    env = GymDoorEnv(obs_type="clouds", observation_height=32, observation_width=32)
    env.reset(seed=0)  # the clouds are rendered
    env.close()
    assert rendering.made_gl_context()
    assert DoorEnv().resolved_start_method() == "forkserver"


def _rollout(envs: gym.vector.VectorEnv, steps: int = 3) -> list[dict]:
    obs, _ = envs.reset(seed=[3, 4])
    observations = [obs]
    for _ in range(steps):
        obs, *_ = envs.step(obs["agent_pos"].copy())  # hold the gripper where it is
        observations.append(obs)
    envs.close()
    return observations


def _assert_same(a: list[dict], b: list[dict]) -> None:
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        assert x.keys() == y.keys()
        for key in x:
            np.testing.assert_array_equal(x[key], y[key], err_msg=key)


# obs_type="state" renders nothing, so forking this test process (which has threads, and may hold GL contexts)
# is safe here; Python warns about the threads all the same.
@pytest.mark.filterwarnings("ignore:This process .* is multi-threaded:DeprecationWarning")
def test_forked_workers_give_the_observations_of_sync_envs():
    config = DoorEnv(obs_type="state", start_method="fork")
    forked = config.create_envs(2, use_async_envs=True)["door"][0]
    assert isinstance(forked, gym.vector.AsyncVectorEnv)
    assert all(isinstance(p, multiprocessing.context.ForkProcess) for p in forked.processes)
    assert forked.call("task") == ("OpenDoor-v0", "OpenDoor-v0")
    sync = config.create_envs(2, use_async_envs=False)["door"][0]
    assert isinstance(sync, gym.vector.SyncVectorEnv)
    _assert_same(_rollout(forked), _rollout(sync))


def test_forked_workers_render_the_clouds_of_sync_envs(tmp_path):
    # A fresh process: no GL context yet, so "auto" forks, and the forked workers render their own clouds.
    script = textwrap.dedent(
        """
        import multiprocessing.context, pickle, sys
        sys.path.insert(0, sys.argv[2])
        from lerobot_objectcentric.env_config import DoorEnv
        from test_env_workers import _rollout

        config = DoorEnv(obs_type="clouds", observation_height=32, observation_width=32)
        assert config.resolved_start_method() == "fork"
        forked = config.create_envs(2, use_async_envs=True)["door"][0]
        assert all(isinstance(p, multiprocessing.context.ForkProcess) for p in forked.processes)
        forked_obs = _rollout(forked)
        sync_obs = _rollout(config.create_envs(2, use_async_envs=False)["door"][0])
        with open(sys.argv[1], "wb") as f:
            pickle.dump((forked_obs, sync_obs), f)
        """
    )
    out = tmp_path / "observations.pkl"
    tests_dir = os.path.dirname(os.path.abspath(__file__))
    result = subprocess.run(
        [sys.executable, "-c", script, str(out), tests_dir], capture_output=True, text=True, timeout=300
    )
    assert result.returncode == 0, result.stderr[-3000:]
    forked_obs, sync_obs = pickle.loads(out.read_bytes())
    assert forked_obs[0]["point_cloud"].shape == (2, 1024, 3)
    _assert_same(forked_obs, sync_obs)
