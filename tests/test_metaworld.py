"""`--env.type=metaworld_pointcloud`: the env, its knobs, success rule, object frame and recording backend."""

import numpy as np
import pytest

pytest.importorskip("metaworld")

from gymnasium.utils.env_checker import check_env

from gym_door.rotations import rotation_about_z
from lerobot_objectcentric.metaworld import record as mw_record
from lerobot_objectcentric.metaworld import tasks
from lerobot_objectcentric.metaworld.config import MetaworldPointcloudEnvConfig
from lerobot_objectcentric.metaworld.env import (
    CONTACT_ONSET_M,
    MetaworldPointcloudEnv,
    metaworld_action_to_pose,
    pose_to_metaworld_action,
)
from lerobot_objectcentric.object_frame import object_rotation_from_points

TASKS = sorted(tasks.TASKS)
SMALL = {"num_points": 128, "scene_num_points": 64, "observation_height": 96, "observation_width": 96}


def _run_expert(env: MetaworldPointcloudEnv, seed: int) -> tuple[bool, list[tuple[bool, bool]]]:
    """Scripted episode through the 10-D actions; (success, per-step (rule, MetaWorld's flag))."""
    env.reset(seed=seed)
    checks = []
    for _ in range(env._max_episode_steps):
        _, _, terminated, truncated, info = env.step(
            env.metaworld_target(env.expert_policy.get_action(env.raw_observation))
        )
        checks.append((env.joint_success(), bool(info["success"])))
        if terminated or truncated:
            break
    return bool(info["is_success"]), checks


def test_env_passes_gymnasium_checker():
    env = MetaworldPointcloudEnv(task="drawer-open-v3", obs_type="full", **SMALL)
    check_env(env, skip_render_check=True)
    obs, _ = env.reset(seed=0)
    assert obs["agent_pos"].shape == (10,) and obs["point_cloud"].shape == (128, 3)
    assert obs["pixels"]["front"].shape == (96, 96, 3) and env.render().dtype == np.uint8
    env.close()


def test_env_is_deterministic_under_a_seed():
    def rollout() -> list[np.ndarray]:
        env = MetaworldPointcloudEnv(
            task="window-open-v3", obs_type="clouds", start_xyz_noise=(0.05, 0.05, 0.0), **SMALL
        )
        obs, _ = env.reset(seed=3)
        out = [obs["point_cloud"], obs["agent_pos"]]
        for _ in range(5):
            obs, *_ = env.step(env.metaworld_target(env.expert_policy.get_action(env.raw_observation)))
            out += [obs["point_cloud"], obs["agent_pos"]]
        env.close()
        return out

    for a, b in zip(rollout(), rollout(), strict=True):
        np.testing.assert_array_equal(a, b)


def test_cloud_camera_one_pass_equals_mujoco_renderers_depth_and_segmentation_passes():
    """The one segmentation pass gives `mujoco.Renderer`'s depth pass and segmentation pass bit for bit (geom ids
    of geoms, -1 elsewhere), across states and two image sizes, and its colour image."""
    import mujoco

    env = MetaworldPointcloudEnv(task="drawer-open-v3", obs_type="clouds", **SMALL)
    env.reset(seed=1)
    camera, data = env._get_camera(), env._env.data
    renderers = {size: mujoco.Renderer(env._env.model, *size) for size in ((96, 96), (64, 80))}
    try:
        for step in range(12):
            if step % 4 == 0:
                for size, renderer in renderers.items():
                    renderer.update_scene(data, camera=camera._camera)
                    renderer.enable_depth_rendering()
                    expected_depth = renderer.render().copy()
                    renderer.enable_segmentation_rendering()
                    segmentation = renderer.render()
                    renderer.disable_segmentation_rendering()
                    expected_rgb = renderer.render().copy()
                    is_geom = segmentation[..., 1] == mujoco.mjtObj.mjOBJ_GEOM
                    expected_ids = np.where(is_geom, segmentation[..., 0], -1)
                    depth, ids = camera.depth_and_geoms(data, *size)
                    np.testing.assert_array_equal(depth, expected_depth, err_msg=f"step {step}, {size}")
                    np.testing.assert_array_equal(ids, expected_ids, err_msg=f"step {step}, {size}")
                    np.testing.assert_array_equal(camera.rgb(data, *size), expected_rgb)
                    assert np.isin(env._object_geoms, ids).any()
            env.step(env.metaworld_target(env.expert_policy.get_action(env.raw_observation)))
    finally:
        for renderer in renderers.values():
            renderer.close()
        env.close()


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"task": "push-v3"}, "task='push-v3' is not supported"),
        ({"object_xy": [0.0, 1.5]}, "object_xy=.*outside the range"),
        ({"object_xy": [0.0]}, "object_xy must be two finite numbers"),
        ({"object_yaw_deg": 60.0}, "object_yaw_deg=60.0 must lie in"),
        ({"obs_type": "pixels"}, "obs_type='pixels' is unknown"),
        ({"episode_length": 600}, "episode_length=600"),
        ({"action_reference": "tcp"}, "action_reference='tcp' is unknown"),
    ],
)
def test_config_rejects_bad_knobs(kwargs, match):
    with pytest.raises(ValueError, match=match):
        MetaworldPointcloudEnvConfig(**kwargs)


def test_config_features_match_the_env():
    cfg = MetaworldPointcloudEnvConfig(task="faucet-open-v3", obs_type="clouds", num_points=128)
    env = cfg.make_env()
    obs, _ = env.reset(seed=0)
    for key, feature in cfg.features.items():
        if key != "action":
            assert obs[key].shape == feature.shape, key
    assert env.action_space.shape == cfg.features["action"].shape == (10,)
    env.close()


def test_action_mapping_round_trips():
    rng = np.random.default_rng(0)
    hand, rot6d = rng.uniform(-0.3, 0.3, 3), rng.normal(size=6)
    action = np.append(rng.uniform(-1, 1, 3), rng.uniform(-1, 1)).astype(np.float32)
    target = metaworld_action_to_pose(action, hand, rot6d, 0.01)
    np.testing.assert_allclose(pose_to_metaworld_action(target, hand, 0.01), action, atol=1e-5)
    far = target.copy()
    far[:3] = hand + 1.0  # a target 1 m away: a full-speed step, clipped
    np.testing.assert_array_equal(pose_to_metaworld_action(far, hand, 0.01)[:3], 1.0)


@pytest.mark.parametrize("reference", ["hand", "mocap"])
def test_action_reference_sets_what_the_target_is_reached_from(reference):
    """ "hand": MetaWorld's mocap moves by (target - measured hand); "mocap": the target becomes the mocap
    target. The recorder's inverse (`metaworld_target`) gives back MetaWorld's action either way."""
    env = MetaworldPointcloudEnv(task="handle-pull-v3", obs_type="state", action_reference=reference)
    env.reset(seed=0)
    mocap = env._env.data.mocap_pos
    for _ in range(5):  # moving: the mocap runs ahead of the hand
        env.step(env.metaworld_target(np.array([0.0, 0.0, -1.0, 1.0])))
    assert np.linalg.norm(mocap[0] - env.hand_position()) > 0.005
    action = np.array([0.3, -0.2, 0.5, 1.0], dtype=np.float32)
    target = env.metaworld_target(action)
    origin = env.action_origin()
    np.testing.assert_allclose(pose_to_metaworld_action(target, origin, 0.01), action, atol=1e-5)
    target = target.copy()
    target[:3] = mocap[0] + [0.004, -0.003, 0.002]
    hand, before = env.hand_position(), mocap[0].copy()
    env.step(target)
    expected = target[:3] if reference == "mocap" else before + np.clip(target[:3] - hand, -0.01, 0.01)
    np.testing.assert_allclose(mocap[0], expected, atol=1e-6)
    env.close()


@pytest.mark.parametrize("task", TASKS)
def test_scripted_expert_succeeds_and_rule_agrees_with_metaworld(task):
    """MetaWorld's own placement draw, unturned: the joint rule matches `info["success"]` at every step."""
    env = MetaworldPointcloudEnv(
        task=task, obs_type="state", terminate_on_success=False, max_episode_steps=200
    )
    success, checks = _run_expert(env, seed=1)
    assert success
    rule, metaworld_flag = np.array(checks).T
    np.testing.assert_array_equal(rule, metaworld_flag)
    assert metaworld_flag.any() and not metaworld_flag[0]
    # Turned by 30 deg and put at the joint value MetaWorld's own episode ended at: the rule still says success.
    final_joint = env.object_joint()
    turned = MetaworldPointcloudEnv(task=task, obs_type="state", object_yaw_deg=30.0)
    turned.reset(seed=1)
    assert not turned.joint_success()
    model, data = turned._env.model, turned._env.data
    data.qpos[model.jnt_qposadr[turned._joint]] = final_joint
    import mujoco

    mujoco.mj_forward(model, data)
    assert turned.joint_success() == rule[-1]
    env.close()
    turned.close()


@pytest.fixture(scope="module")
def object_clouds() -> dict[str, np.ndarray]:
    clouds = {}
    for task in TASKS:
        env = MetaworldPointcloudEnv(task=task, obs_type="clouds", num_points=256, scene_num_points=16)
        clouds[task] = env.reset(seed=0)[0]["point_cloud"].astype(np.float64)
        env.close()
    return clouds


@pytest.mark.parametrize("task", TASKS)
def test_object_frame_properties_on_each_object(object_clouds, task):
    cloud = object_clouds[task]
    frame = object_rotation_from_points(cloud)
    np.testing.assert_allclose(frame.T @ frame, np.eye(3), atol=1e-12)
    assert np.isclose(np.linalg.det(frame), 1.0)
    np.testing.assert_array_equal(frame[:, 2], [0.0, 0.0, 1.0])
    # The side the robot works from faces the robot: X points back towards the base (-y) in every task.
    assert frame[1, 0] < -0.9
    # Deterministic and independent of the points' order.
    permuted = cloud[np.random.default_rng(0).permutation(len(cloud))]
    np.testing.assert_allclose(object_rotation_from_points(permuted), frame, atol=1e-12)
    # Equivariant under turns about the base's vertical axis and small translations (bearing kept).
    for angle, offset in [(0.4, (0.02, -0.03, 0.1)), (-1.2, (-0.05, 0.04, 0.0)), (2.5, (0.0, 0.0, -0.2))]:
        motion = rotation_about_z(angle)
        moved = object_rotation_from_points(cloud @ motion.T + np.asarray(offset))
        np.testing.assert_allclose(moved, motion @ frame, atol=1e-9)


def test_recorder_backend_records_a_replayable_demo():
    cfg = MetaworldPointcloudEnvConfig(task="drawer-open-v3", obs_type="clouds", **SMALL)
    mw_record.apply_record_defaults(cfg)
    assert cfg.object_xy == list(tasks.TASKS["drawer-open-v3"].centre_xy) and cfg.placement_noise
    env = mw_record.make_env(cfg)
    seed, frames = mw_record.simulate_episode(env, 0)
    assert seed == 0 and frames is not None
    features = mw_record.features(cfg, use_videos=False)
    assert set(frames[0]) == set(features)
    for key, feature in features.items():
        assert frames[0][key].shape == tuple(feature["shape"]) and frames[0][key].dtype == np.dtype(
            feature["dtype"]
        )
    labels = np.stack([f["observation.contact_label"] for f in frames])
    assert labels.sum(axis=1).min() >= 1
    assert "drawer" in mw_record.task(cfg).lower()
    # The recorded 10-D actions, replayed open-loop from the same seed, open the drawer again.
    replay = mw_record.make_env(cfg)
    replay.reset(seed=0)
    for frame in frames:
        *_, info = replay.step(frame["action"])
    assert info["is_success"]
    env.close()
    replay.close()


def test_contact_label_is_where_the_expert_moves_the_handle_not_where_it_brushed_it():
    """Issue 38: handle-pull's expert grazes the grip on its way (seeds 2, 7, 11: 8-11 cm to the side of
    `handleRight`) before it lifts the grip at `handleRight`'s x; the label is the touch that lifts it."""
    cfg = MetaworldPointcloudEnvConfig(task="handle-pull-v3", obs_type="state")
    mw_record.apply_record_defaults(cfg)
    env = cfg.make_env(terminate_on_success=True)
    for seed in (2, 7, 11):
        env.reset(seed=seed)
        data = env._env.data
        touches = []
        for _ in range(200):
            *_, terminated, _, info = env.step(
                env.metaworld_target(env.expert_policy.get_action(env.raw_observation))
            )
            touches.append(env.contact_point())
            if terminated:
                break
        assert info["is_success"] and env.contact_fixed
        handle = data.site("handleRight").xpos
        first = next(p for p in touches if np.isfinite(p).all())
        # The first touch lay far to the side, the label lies at the lifting place, on the grip's front face.
        assert abs(first[0] - handle[0]) > 0.06
        offset = env.contact_point() - handle
        assert abs(offset[0]) < 0.03 and -0.025 < offset[1] < -0.01 and abs(offset[2]) < 0.02
    env.close()


def test_contact_label_is_fixed_when_the_object_starts_to_move():
    env = MetaworldPointcloudEnv(task="drawer-open-v3", obs_type="state", terminate_on_success=True)
    env.reset(seed=0)
    assert env.contact is None and not env.contact_fixed and np.isnan(env.contact_point()).all()
    error0, fixed_at = env.success_error(), None
    for t in range(200):
        *_, terminated, _, _ = env.step(
            env.metaworld_target(env.expert_policy.get_action(env.raw_observation))
        )
        if fixed_at is None and env.contact_fixed:
            fixed_at, label = t, env.contact
            assert error0 - env.success_error() >= CONTACT_ONSET_M
        if terminated:
            break
    assert fixed_at is not None and env.contact is label  # not replaced by later touches
    env.close()


def _handle_pull_episode(env: MetaworldPointcloudEnv, policy, seed: int) -> tuple[bool, int, int]:
    """(success, steps, downward hand steps > 3 mm after the lever first rose 5 mm) of one episode."""
    env.reset(seed=seed)
    hand_z, joint = [env.hand_position()[2]], [env.object_joint()]
    for _ in range(300):
        *_, terminated, _, info = env.step(env.metaworld_target(policy.get_action(env.raw_observation)))
        hand_z.append(env.hand_position()[2])
        joint.append(env.object_joint())
        if terminated:
            break
    risen = np.flatnonzero(np.array(joint) - joint[0] >= 0.005)
    after_lift = np.diff(hand_z)[risen[0] :] if len(risen) else np.zeros(0)
    return bool(info["is_success"]), len(hand_z) - 1, int((after_lift < -0.003).sum())


@pytest.mark.parametrize("placement", ["train", "standard"])
def test_smooth_handle_pull_expert_lifts_in_one_motion(placement):
    """Issue 38: MetaWorld's handle-pull expert ratchets (its hand slips up the grip, drops and lifts again);
    ours, through the 10-D actions, lifts the lever without descending again, in fewer steps. `train`: the
    recorder's training placement and varied hand starts; `standard`: MetaWorld's own draw and hand start."""
    from lerobot_objectcentric.metaworld.experts import SmoothHandlePullV3Policy

    cfg = MetaworldPointcloudEnvConfig(task="handle-pull-v3", obs_type="state")
    if placement == "train":
        mw_record.apply_record_defaults(cfg)
    env = cfg.make_env(terminate_on_success=True)
    for seed in (1, 38):
        success, steps, drops = _handle_pull_episode(env, SmoothHandlePullV3Policy(), seed)
        assert success and steps <= 100 and drops == 0, (seed, success, steps, drops)
        mw_success, mw_steps, mw_drops = _handle_pull_episode(env, env.expert_policy, seed)
        assert mw_success and mw_drops >= 10 and mw_steps > steps
    env.close()


def test_mocap_reference_records_the_press_that_lifts_handle_pull():
    """With `action_reference="mocap"` the recorded targets show where the smooth expert drives the hand while it
    lifts the lever (into the grip, above the hand); with the default they sit on the hand (issue 38). The
    recorded targets replay to success."""
    frames_of = {}
    for reference in ("hand", "mocap"):
        cfg = MetaworldPointcloudEnvConfig(
            task="handle-pull-v3", obs_type="clouds", action_reference=reference, **SMALL
        )
        mw_record.apply_record_defaults(cfg)
        env = mw_record.make_env(cfg)
        seed, frames = mw_record.simulate_episode(env, 3)
        assert frames is not None
        replay = mw_record.make_env(cfg)
        replay.reset(seed=seed)
        for frame in frames:
            *_, info = replay.step(frame["action"])
        assert info["is_success"]
        env.close()
        replay.close()
        frames_of[reference] = frames
    joint = np.array([f["object_joint"][0] for f in frames_of["mocap"]])
    lifting = np.flatnonzero(joint - joint[0] >= 0.005)
    for reference, frames in frames_of.items():
        offset = np.array([frames[t]["action"][:3] - frames[t]["observation.state"][:3] for t in lifting])
        if reference == "mocap":
            assert np.median(offset[:, 1]) > 0.01 and np.median(offset[:, 2]) > 0.01
        else:
            assert np.abs(np.median(offset[:, 1])) < 0.002 and np.median(offset[:, 2]) < 0.005


def test_recorder_runs_the_smooth_expert_for_handle_pull_only():
    from lerobot_objectcentric.metaworld import experts

    handle = MetaworldPointcloudEnv(task="handle-pull-v3", obs_type="state")
    drawer = MetaworldPointcloudEnv(task="drawer-open-v3", obs_type="state")
    assert isinstance(experts.expert_policy(handle), experts.SmoothHandlePullV3Policy)
    assert experts.expert_policy(drawer) is drawer.expert_policy
    handle.close()
    drawer.close()


def test_recorder_defaults_fill_only_the_knobs_left_unset():
    defaults = MetaworldPointcloudEnvConfig(task="window-open-v3")
    mw_record.apply_record_defaults(defaults)
    assert defaults.start_xyz_noise == list(mw_record.RECORD_START_XYZ_NOISE)
    assert defaults.start_yaw_noise_deg == mw_record.RECORD_START_YAW_NOISE_DEG
    given = MetaworldPointcloudEnvConfig(task="window-open-v3", start_yaw_noise_deg=5.0, object_yaw_deg=10.0)
    mw_record.apply_record_defaults(given)
    assert given.start_yaw_noise_deg == 5.0 and given.object_yaw_deg == 10.0
    assert given.start_xyz_noise == list(mw_record.RECORD_START_XYZ_NOISE)
    # Unset outside the recorder: the hand starts where MetaWorld puts it.
    assert MetaworldPointcloudEnvConfig(task="window-open-v3").gym_kwargs["start_yaw_noise_deg"] == 0.0


def test_backend_is_registered_with_the_recorder():
    from lerobot_objectcentric.record import recording_backend

    assert recording_backend("metaworld_pointcloud").simulate_episode is mw_record.simulate_episode


@pytest.mark.parametrize("task", ["handle-pull-v3", "door-open-v3"])
def test_sawyer_claws_shut_on_nothing_read_below_its_band_so_the_tracker_holds_nothing(task):
    """The Sawyer's claws stop 29.7 mm apart: inside the 2F-85's band, where p* rode up with the empty claws on
    handle-pull (issue 38); below the Sawyer's own band, which the recorder's `robot_type` names."""
    import torch

    from lerobot_objectcentric.contact.gripper import GRIPPER_BANDS, ROBOTIQ_2F85
    from lerobot_objectcentric.contact.tracking import track_contact_point

    sawyer = GRIPPER_BANDS[mw_record.robot_type(MetaworldPointcloudEnvConfig(task=task))]
    env = MetaworldPointcloudEnv(task=task, obs_type="state")
    obs, _ = env.reset(seed=0)
    target = obs["agent_pos"].astype(np.float64)
    target[:3] = np.clip(target[:3] + np.array([0.0, 0.0, 0.05]), tasks.HAND_LOW, tasks.HAND_HIGH)
    target[9] = 0.0  # shut the claws, away from the object
    candidate = torch.from_numpy(target[None, :3] + 0.02).float()  # p* 3.5 cm from the hand
    tracks = {"sawyer": None, "2f85": None}
    readings, attached = [], {name: [] for name in tracks}
    for _ in range(40):
        obs, *_ = env.step(target)
        assert env._gripper_object_touch() is None
        readings.append(float(obs["agent_pos"][9]))
        for name, band in (("sawyer", sawyer), ("2f85", ROBOTIQ_2F85)):
            tracks[name] = track_contact_point(
                tracks[name],
                candidate,
                torch.tensor([5]),
                torch.from_numpy(obs["agent_pos"][None]),
                band.grasp_width,
                0.06,
                band.empty_width,
            )
            attached[name].append(bool(tracks[name].attached[0]))
    env.close()
    shut = int(np.argmax(np.array(readings) < sawyer.empty_width))  # the first step the claws read shut
    assert readings[shut] < sawyer.empty_width and max(readings[shut:]) < sawyer.empty_width
    assert not any(attached["sawyer"][shut:])
    assert all(attached["2f85"][shut:])  # the band before: p* held by the empty claws


@pytest.mark.slow
def test_record_train_eval_through_the_console_scripts(tmp_path):
    """4 drawer demos -> 20 training steps -> 2 evaluation episodes, through the installed console scripts."""
    import json
    import os
    import subprocess
    import sys
    from pathlib import Path

    bin_dir = Path(sys.executable).parent
    env = {**os.environ, "MUJOCO_GL": "egl", "HF_HUB_OFFLINE": "1"}
    sensing = ["--env.obs_type=clouds", "--env.num_points=128", "--env.scene_num_points=64"]
    task = ["--env.type=metaworld_pointcloud", "--env.task=drawer-open-v3"]
    data = tmp_path / "data"
    subprocess.run(
        [
            bin_dir / "lerobot-door-record",
            *task,
            *sensing,
            "--num_episodes=4",
            "--repo_id=local/mw",
            f"--root={data}",
        ],
        check=True,
        env=env,
    )
    config = Path(__file__).parents[1] / "configs" / "objectcentric_act_cpu.json"
    subprocess.run(
        [
            bin_dir / "lerobot-train",
            f"--config_path={config}",
            "--policy.object_frame=object",
            "--policy.num_points=128",
            "--dataset.repo_id=local/mw",
            f"--dataset.root={data}",
            "--steps=20",
            "--save_freq=20",
            "--batch_size=4",
            "--num_workers=0",
            f"--output_dir={tmp_path / 'train'}",
        ],
        check=True,
        env=env,
    )
    subprocess.run(
        [
            bin_dir / "lerobot-eval",
            f"--policy.path={tmp_path / 'train/checkpoints/000020/pretrained_model'}",
            *task,
            *sensing,
            "--env.episode_length=20",
            "--eval.n_episodes=2",
            "--eval.batch_size=1",
            "--policy.device=cpu",
            f"--output_dir={tmp_path / 'eval'}",
        ],
        check=True,
        env=env,
    )
    overall = json.loads((tmp_path / "eval" / "eval_info.json").read_text())["overall"]
    assert overall["n_episodes"] == 2 and 0.0 <= overall["pc_success"] <= 100.0


def test_policy_object_frame_defaults_to_the_door_rule_and_checks_its_value():
    from lerobot_objectcentric.policies.objectcentric_act import ObjectCentricACTConfig

    assert ObjectCentricACTConfig().object_frame == "door"
    with pytest.raises(ValueError, match="`object_frame` must be one of"):
        ObjectCentricACTConfig(object_frame="box")
