"""The contact tracker's band per gripper (`contact.gripper`): its checks, the dataset that carries it (its
`robot_type`), and the policy that takes it from there at training."""

import numpy as np
import pytest
from lerobot.datasets.dataset_metadata import LeRobotDatasetMetadata
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.policies.factory import make_policy

import lerobot_objectcentric  # noqa: F401  (registers the policy, the envs and their recording backends)
from gym_door.robots import ROBOTS
from lerobot_objectcentric.contact import ContactPointConfig
from lerobot_objectcentric.contact.gripper import (
    DEFAULT_GRIPPER_BAND,
    GRIPPER_BANDS,
    ROBOTIQ_2F85,
    SAWYER_CLAWS,
    GripperBand,
    gripper_band,
    resolve_band,
)
from lerobot_objectcentric.env_config import DoorEnv
from lerobot_objectcentric.metaworld import record as mw_record
from lerobot_objectcentric.metaworld.config import MetaworldPointcloudEnvConfig
from lerobot_objectcentric.policies.objectcentric_act import ObjectCentricACTConfig, ObjectCentricACTPolicy
from lerobot_objectcentric.record import RECORDING_BACKENDS

NUM_POINTS = 16
TINY = {
    "device": "cpu",
    "chunk_size": 2,
    "n_action_steps": 2,
    "num_points": NUM_POINTS,
    "contact_topk": 4,
    "dim_model": 16,
    "n_heads": 2,
    "dim_feedforward": 16,
    "n_encoder_layers": 1,
    "n_vae_encoder_layers": 1,
    "latent_dim": 4,
    "pointnet_widths": (8, 8, 8, 16),
    "pointnet_head_widths": (8, 8, 8),
    "dp3_hidden": (8, 8, 8),
    "dp3_out_channels": 8,
}


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"empty_width": 0.005, "grasp_width": 0.0}, "tracking_grasp_width"),
        ({"empty_width": -0.001, "grasp_width": 0.03}, "tracking_empty_width"),
        ({"empty_width": 0.03, "grasp_width": 0.03}, r"tracking_empty_width. must be in \[0, tracking_grasp"),
    ],
)
def test_bad_bands_are_rejected_naming_the_field(kwargs, match):
    with pytest.raises(ValueError, match=match):
        GripperBand(**kwargs)


def test_an_explicit_width_is_checked_against_the_band_it_is_completed_with():
    """0.033 is a valid empty width for the Sawyer (grasp 0.035), not for the 2F-85 (grasp 0.03)."""
    assert resolve_band(0.033, None, "sawyer") == GripperBand(0.033, SAWYER_CLAWS.grasp_width)
    with pytest.raises(ValueError, match="tracking_empty_width"):
        resolve_band(0.033, None, "panda")
    with pytest.raises(ValueError, match="tracking_empty_width"):
        ObjectCentricACTConfig(device="cpu", tracking_empty_width=0.033).apply_gripper_band("ur5e")


def test_every_recorded_arm_has_a_band_and_unknown_ones_get_the_default():
    assert set(ROBOTS) <= set(GRIPPER_BANDS)  # each door-world arm (all carry the 2F-85)
    assert {GRIPPER_BANDS[robot] for robot in ROBOTS} == {ROBOTIQ_2F85}
    assert mw_record.robot_type(MetaworldPointcloudEnvConfig()) in GRIPPER_BANDS
    assert gripper_band(None) == gripper_band("so100") == DEFAULT_GRIPPER_BAND == ROBOTIQ_2F85
    # The door world's band is the tracker's band from before there was one per gripper.
    assert (ROBOTIQ_2F85.empty_width, ROBOTIQ_2F85.grasp_width) == (0.005, 0.03)


def _record(root, env_type: str, env_cfg) -> LeRobotDatasetMetadata:
    """A two-frame dataset with `env_type`'s recorder's `robot_type`, written and read back from disk."""
    cfg = MetaworldPointcloudEnvConfig(obs_type="clouds", num_points=NUM_POINTS, scene_num_points=NUM_POINTS)
    features = mw_record.features(cfg, use_videos=False)
    robot_type = RECORDING_BACKENDS[env_type].robot_type(env_cfg)
    dataset = LeRobotDataset.create("local/band", fps=10, features=features, root=root, robot_type=robot_type)
    rng = np.random.default_rng(0)
    for _ in range(2):
        frame = {k: rng.standard_normal(ft["shape"]).astype(ft["dtype"]) for k, ft in features.items()}
        dataset.add_frame({**frame, "task": "open"})
    dataset.save_episode()
    dataset.finalize()
    return LeRobotDatasetMetadata("local/band", root=root)


@pytest.mark.parametrize(
    ("env_type", "env_cfg", "band"),
    [
        ("metaworld_pointcloud", MetaworldPointcloudEnvConfig(), SAWYER_CLAWS),
        ("door", DoorEnv(robot="panda"), ROBOTIQ_2F85),
        ("door", DoorEnv(robot="ur5e"), ROBOTIQ_2F85),
    ],
)
def test_the_policy_made_from_a_dataset_takes_its_grippers_band(tmp_path, env_type, env_cfg, band):
    meta = _record(tmp_path / "ds", env_type, env_cfg)
    assert gripper_band(meta.robot_type) == band  # the save / load round trip kept it
    policy = make_policy(ObjectCentricACTConfig(**TINY), ds_meta=meta)
    assert (policy.config.tracking_empty_width, policy.config.tracking_grasp_width) == (
        band.empty_width,
        band.grasp_width,
    )
    # The checkpoint stores the numbers: loaded again (with no dataset, as `lerobot-eval` does), they stay.
    policy.save_pretrained(tmp_path / "ckpt")
    loaded = ObjectCentricACTPolicy.from_pretrained(tmp_path / "ckpt")
    assert ContactPointConfig.of(loaded.config) == ContactPointConfig.of(policy.config)


def test_explicit_widths_win_over_the_datasets_band(tmp_path):
    meta = _record(tmp_path / "ds", "metaworld_pointcloud", MetaworldPointcloudEnvConfig())
    policy = make_policy(ObjectCentricACTConfig(**TINY, tracking_empty_width=0.02), ds_meta=meta)
    assert (policy.config.tracking_empty_width, policy.config.tracking_grasp_width) == (0.02, 0.035)


def test_a_stored_band_is_kept_when_the_policy_is_made_again_with_another_dataset():
    """A checkpoint trained before the band was per gripper holds the 2F-85's numbers: they stay."""
    config = ObjectCentricACTConfig(**TINY, tracking_empty_width=0.005, tracking_grasp_width=0.03)
    config.apply_gripper_band("sawyer")
    assert (config.tracking_empty_width, config.tracking_grasp_width) == (0.005, 0.03)


def test_without_a_dataset_the_policy_and_the_estimator_use_the_2f85_band():
    from lerobot.configs import FeatureType, PolicyFeature
    from lerobot.utils.constants import ACTION, OBS_STATE

    from lerobot_objectcentric.constants import OBS_POINT_CLOUD

    features = {
        OBS_STATE: PolicyFeature(FeatureType.STATE, (10,)),
        OBS_POINT_CLOUD: PolicyFeature(FeatureType.STATE, (NUM_POINTS, 3)),
    }
    config = ObjectCentricACTConfig(
        **TINY, input_features=features, output_features={ACTION: PolicyFeature(FeatureType.ACTION, (10,))}
    )
    assert config.tracking_empty_width is None and config.tracking_grasp_width is None
    policy = ObjectCentricACTPolicy(config)
    assert (policy.config.tracking_empty_width, policy.config.tracking_grasp_width) == (0.005, 0.03)
    assert ContactPointConfig().tracking_band() == ROBOTIQ_2F85
