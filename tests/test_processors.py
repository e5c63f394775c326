"""Processor steps: point-cloud resampling and door pose, alone and through a saved pipeline."""

import numpy as np
import pytest
import torch
from lerobot.configs import FeatureType, PipelineFeatureType, PolicyFeature
from lerobot.processor import PolicyProcessorPipeline, ProcessorStepRegistry
from lerobot.processor.converters import create_transition
from lerobot.utils.constants import OBS_STATE

from gym_door.rotations import rotation_about_z
from lerobot_objectcentric.constants import OBS_DOOR_ROTATION, OBS_POINT_CLOUD, OBS_SCENE_POINT_CLOUD
from lerobot_objectcentric.processors import DoorPoseProcessorStep, PointCloudProcessorStep


def door_cloud(angle: float, num_points: int, seed: int = 0) -> torch.Tensor:
    """A flat panel 0.5 m wide, 0.8 m high, with a handle 8 cm out on +X, turned by `angle` about Z."""
    rng = np.random.default_rng(seed)
    count = num_points - 20
    panel = np.column_stack([np.zeros(count), rng.uniform(0.0, 0.5, count), rng.uniform(0.0, 0.8, count)])
    handle = np.column_stack([np.full(20, 0.08), np.linspace(0.36, 0.48, 20), np.full(20, 0.4)])
    points = np.concatenate([panel, handle]) @ rotation_about_z(angle).T + np.array([0.6, 0.1, 0.2])
    return torch.from_numpy(points).float()


def observation_transition(observation: dict) -> dict:
    return create_transition(observation=observation)


def test_steps_are_registered_by_name():
    assert ProcessorStepRegistry.get("objectcentric_point_cloud") is PointCloudProcessorStep
    assert ProcessorStepRegistry.get("objectcentric_door_pose") is DoorPoseProcessorStep


def test_point_cloud_step_adds_batch_and_resamples_any_count():
    step = PointCloudProcessorStep(keys=[OBS_POINT_CLOUD, OBS_SCENE_POINT_CLOUD], num_points=128)
    observation = {OBS_POINT_CLOUD: door_cloud(0.0, 300), OBS_SCENE_POINT_CLOUD: torch.randn(2, 50, 3)}
    out = step(observation_transition(observation))["observation"]
    assert out[OBS_POINT_CLOUD].shape == (1, 128, 3)
    assert out[OBS_SCENE_POINT_CLOUD].shape == (2, 128, 3)
    assert observation[OBS_POINT_CLOUD].shape == (300, 3)  # input not mutated


def test_point_cloud_step_passes_ready_batches_through():
    cloud = torch.randn(4, 64, 3)
    out = PointCloudProcessorStep(num_points=64)(observation_transition({OBS_POINT_CLOUD: cloud}))
    assert out["observation"][OBS_POINT_CLOUD] is cloud


def test_point_cloud_step_crops():
    cloud = torch.cat([torch.rand(100, 3), torch.rand(100, 3) + 5.0])
    step = PointCloudProcessorStep(num_points=64, crop_box=[[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]])
    out = step(observation_transition({OBS_POINT_CLOUD: cloud}))["observation"][OBS_POINT_CLOUD]
    assert out.shape == (1, 64, 3) and out.max() <= 1.0


@pytest.mark.parametrize(
    ("observation", "match"),
    [
        ({OBS_STATE: torch.zeros(1, 10)}, "observation has no 'observation.point_cloud'"),
        (
            {OBS_POINT_CLOUD: torch.full((10, 3), float("nan"))},
            "'observation.point_cloud' contains NaN or inf",
        ),
        (
            {OBS_POINT_CLOUD: torch.full((1, 10, 3), float("inf"))},
            "'observation.point_cloud' contains NaN or inf",
        ),
        ({OBS_POINT_CLOUD: torch.zeros(10, 2)}, r"'observation.point_cloud' must be \(N, 3\) or \(B, N, 3\)"),
        ({OBS_POINT_CLOUD: torch.zeros(0, 3)}, "'observation.point_cloud' is empty"),
    ],
    ids=["missing", "nan", "inf", "shape", "empty"],
)
@pytest.mark.parametrize(
    "step", [PointCloudProcessorStep(num_points=8), DoorPoseProcessorStep()], ids=["cloud", "pose"]
)
def test_steps_reject_bad_clouds(step, observation, match):
    with pytest.raises(ValueError, match=match):
        step(observation_transition(observation))


def test_point_cloud_step_rejects_bad_config():
    with pytest.raises(ValueError, match="num_points must be >= 1"):
        PointCloudProcessorStep(num_points=0)
    with pytest.raises(ValueError, match="crop_box must be"):
        PointCloudProcessorStep(crop_box=[[0.0, 0.0], [1.0, 1.0]])


def test_point_cloud_step_names_key_when_crop_keeps_nothing():
    step = PointCloudProcessorStep(num_points=8, crop_box=[[5.0, 5.0, 5.0], [6.0, 6.0, 6.0]])
    with pytest.raises(ValueError, match=r"'observation\.point_cloud': no point lies inside"):
        step(observation_transition({OBS_POINT_CLOUD: torch.rand(20, 3)}))


def test_door_pose_step_writes_world_to_door_rotation():
    angles = [0.4, -1.2]
    cloud = torch.stack([door_cloud(angle, 256, seed) for seed, angle in enumerate(angles)])
    out = DoorPoseProcessorStep()(observation_transition({OBS_POINT_CLOUD: cloud}))["observation"]
    rotation = out[OBS_DOOR_ROTATION]
    assert rotation.shape == (2, 3, 3) and rotation.dtype == torch.float32
    for r, angle in zip(rotation, angles, strict=True):
        np.testing.assert_allclose(r.numpy(), rotation_about_z(angle).T, atol=1e-5)


def test_door_pose_step_rejects_collinear_cloud():
    line = torch.linspace(0, 1, 30)[:, None] * torch.tensor([[0.1, 0.2, 0.3]])
    with pytest.raises(ValueError, match=r"'observation\.point_cloud': door cloud is degenerate"):
        DoorPoseProcessorStep()(observation_transition({OBS_POINT_CLOUD: line}))


def test_door_pose_step_disabled_writes_identity():
    cloud = door_cloud(0.7, 64).unsqueeze(0).expand(3, 64, 3)
    out = DoorPoseProcessorStep(enabled=False)(observation_transition({OBS_POINT_CLOUD: cloud}))
    torch.testing.assert_close(out["observation"][OBS_DOOR_ROTATION], torch.eye(3).expand(3, 3, 3))


def test_transform_features():
    features = {
        PipelineFeatureType.OBSERVATION: {OBS_POINT_CLOUD: PolicyFeature(FeatureType.STATE, (2000, 3))}
    }
    features = PointCloudProcessorStep(num_points=512).transform_features(features)
    features = DoorPoseProcessorStep().transform_features(features)
    observation = features[PipelineFeatureType.OBSERVATION]
    assert observation[OBS_POINT_CLOUD].shape == (512, 3)
    assert observation[OBS_DOOR_ROTATION] == PolicyFeature(FeatureType.STATE, (3, 3))


@pytest.mark.parametrize("enabled", [True, False])
def test_pipeline_round_trips_through_save_and_load(tmp_path, enabled):
    steps = [
        PointCloudProcessorStep(num_points=200, crop_box=[[-2.0, -2.0, -2.0], [2.0, 2.0, 2.0]], seed=5),
        DoorPoseProcessorStep(enabled=enabled),
    ]
    pipeline = PolicyProcessorPipeline(steps=steps, name="policy_preprocessor")
    pipeline.save_pretrained(tmp_path)
    loaded = PolicyProcessorPipeline.from_pretrained(tmp_path, config_filename="policy_preprocessor.json")
    assert [type(step) for step in loaded.steps] == [PointCloudProcessorStep, DoorPoseProcessorStep]
    assert [step.get_config() for step in loaded.steps] == [step.get_config() for step in steps]

    batch = {OBS_POINT_CLOUD: torch.stack([door_cloud(0.3, 150), door_cloud(2.5, 400, seed=1)[:150]])}
    expected, actual = pipeline(dict(batch)), loaded(dict(batch))
    for key in (OBS_POINT_CLOUD, OBS_DOOR_ROTATION):
        torch.testing.assert_close(actual[key], expected[key], rtol=0, atol=0)
