"""Tests of the DP3 baseline: encoder, config validation, policy, processors, save/load round trip."""

import pytest
import torch
from lerobot.configs import FeatureType, PolicyFeature
from lerobot.policies.factory import get_policy_class, make_pre_post_processors
from lerobot.utils.constants import ACTION, OBS_STATE

from lerobot_objectcentric.constants import OBS_CONTACT_LABEL, OBS_POINT_CLOUD, OBS_SCENE_POINT_CLOUD
from lerobot_objectcentric.models.dp3_encoder import DP3Encoder
from lerobot_objectcentric.policies.dp3 import DP3Config, DP3Policy, make_dp3_pre_post_processors
from lerobot_objectcentric.policies.dp3.processor_dp3 import DP3PointCloudProcessorStep

STATE_DIM = 10
NUM_POINTS = 64


def _features(num_points: int = NUM_POINTS, action_shape: tuple[int, ...] = (STATE_DIM,)):
    """Input and output features as `make_policy` would fill them from the door dataset."""
    inputs = {
        OBS_STATE: PolicyFeature(FeatureType.STATE, (STATE_DIM,)),
        OBS_SCENE_POINT_CLOUD: PolicyFeature(FeatureType.STATE, (num_points, 3)),
        OBS_POINT_CLOUD: PolicyFeature(FeatureType.STATE, (num_points, 3)),
        OBS_CONTACT_LABEL: PolicyFeature(FeatureType.STATE, (num_points,)),
        "observation.images.front": PolicyFeature(FeatureType.VISUAL, (3, 32, 32)),
    }
    return inputs, {ACTION: PolicyFeature(FeatureType.ACTION, action_shape)}


def _config(**overrides) -> DP3Config:
    inputs, outputs = _features()
    kwargs = {
        "device": "cpu",
        "push_to_hub": False,
        "input_features": inputs,
        "output_features": outputs,
        "num_points": NUM_POINTS,
        "down_dims": (32, 64),
        "diffusion_step_embed_dim": 16,
        "num_inference_steps": 3,
        **overrides,
    }
    return DP3Config(**kwargs)


def _stats() -> dict[str, dict[str, torch.Tensor]]:
    vector = {"min": -torch.ones(STATE_DIM), "max": torch.ones(STATE_DIM) * 2.0}
    cloud = {"min": torch.full((3,), -0.5), "max": torch.full((3,), 1.5)}
    return {OBS_STATE: dict(vector), ACTION: dict(vector), OBS_SCENE_POINT_CLOUD: cloud}


def _train_batch(config: DP3Config, batch_size: int = 3) -> dict[str, torch.Tensor]:
    generator = torch.Generator().manual_seed(0)
    steps = config.n_obs_steps
    return {
        OBS_STATE: torch.rand(batch_size, steps, STATE_DIM, generator=generator),
        OBS_SCENE_POINT_CLOUD: torch.rand(batch_size, steps, NUM_POINTS, 3, generator=generator),
        ACTION: torch.rand(batch_size, config.horizon, STATE_DIM, generator=generator),
        "action_is_pad": torch.zeros(batch_size, config.horizon, dtype=torch.bool),
    }


def _observation(batch_size: int = 2, seed: int = 1) -> dict[str, torch.Tensor]:
    generator = torch.Generator().manual_seed(seed)
    return {
        OBS_STATE: torch.rand(batch_size, STATE_DIM, generator=generator),
        OBS_SCENE_POINT_CLOUD: torch.rand(batch_size, NUM_POINTS, 3, generator=generator),
    }


def _clone(batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    return {key: value.clone() for key, value in batch.items()}


def _assert_same(batch: dict[str, torch.Tensor], reference: dict[str, torch.Tensor]) -> None:
    assert batch.keys() == reference.keys()
    for key in reference:
        torch.testing.assert_close(batch[key], reference[key], rtol=0, atol=0)


@pytest.fixture
def policy() -> DP3Policy:
    torch.manual_seed(0)
    return DP3Policy(_config())


def test_encoder_maps_clouds_to_out_channels():
    encoder = DP3Encoder(out_channels=64)
    assert encoder(torch.randn(4, 100, 3)).shape == (4, 64)
    assert DP3Encoder(in_channels=6, out_channels=8, hidden=(16,))(torch.randn(2, 5, 6)).shape == (2, 8)


def test_encoder_is_invariant_to_point_order():
    torch.manual_seed(0)
    encoder = DP3Encoder()
    points = torch.randn(3, 200, 3)
    shuffled = points[:, torch.randperm(200)]
    torch.testing.assert_close(encoder(shuffled), encoder(points))


def test_encoder_raises_error_if_points_have_wrong_shape():
    with pytest.raises(ValueError, match=r"\(B, N, 3\)"):
        DP3Encoder()(torch.randn(4, 100, 6))


def test_config_keeps_only_state_and_scene_cloud():
    config = _config()
    config.validate_features()
    assert list(config.input_features) == [OBS_STATE, OBS_SCENE_POINT_CLOUD]
    assert config.image_features == {}
    assert config.type == "dp3"


@pytest.mark.parametrize("missing", [OBS_STATE, OBS_SCENE_POINT_CLOUD])
def test_config_raises_error_if_input_is_missing(missing):
    inputs, outputs = _features()
    del inputs[missing]
    config = _config(input_features=inputs, output_features=outputs)
    with pytest.raises(ValueError, match=f"needs the input feature `{missing}`"):
        config.validate_features()


def test_config_raises_error_if_action_is_not_a_vector():
    inputs, outputs = _features(action_shape=(STATE_DIM, 2))
    with pytest.raises(ValueError, match=r"`action` must have shape \(action_dim,\)"):
        _config(input_features=inputs, output_features=outputs).validate_features()


def test_config_raises_error_if_action_is_missing():
    inputs, _ = _features()
    with pytest.raises(ValueError, match="needs the output feature `action`"):
        _config(input_features=inputs, output_features={}).validate_features()


def test_config_raises_error_if_cloud_is_not_xyz():
    inputs, outputs = _features()
    inputs[OBS_SCENE_POINT_CLOUD] = PolicyFeature(FeatureType.STATE, (NUM_POINTS, 6))
    with pytest.raises(ValueError, match=rf"`{OBS_SCENE_POINT_CLOUD}` must have shape \(num_points, 3\)"):
        _config(input_features=inputs, output_features=outputs).validate_features()


def test_config_raises_error_if_horizon_does_not_fit_unet():
    with pytest.raises(ValueError, match="horizon should be an integer multiple"):
        _config(horizon=6)


def test_config_raises_error_if_action_steps_exceed_horizon():
    with pytest.raises(ValueError, match="`n_action_steps` \\(16\\) must be at most"):
        _config(n_action_steps=16)


def test_config_uses_ddim_with_sample_prediction():
    config = DP3Config(device="cpu")
    assert (config.noise_scheduler_type, config.prediction_type) == ("DDIM", "sample")
    assert (config.num_train_timesteps, config.num_inference_steps) == (100, 10)
    assert (config.n_obs_steps, config.horizon, config.n_action_steps) == (2, 16, 8)


def test_factory_finds_policy_class():
    assert get_policy_class("dp3") is DP3Policy


def test_forward_returns_finite_loss_and_gradients(policy):
    batch = _train_batch(policy.config)
    reference = _clone(batch)
    loss, output = policy.forward(batch)
    assert loss.shape == () and torch.isfinite(loss) and output is None
    loss.backward()
    for module in (
        policy.diffusion.point_cloud_encoder,
        policy.diffusion.state_encoder,
        policy.diffusion.unet,
    ):
        assert all(p.grad is not None and torch.isfinite(p.grad).all() for p in module.parameters())
    _assert_same(batch, reference)


def test_forward_raises_error_if_cloud_is_missing(policy):
    batch = _train_batch(policy.config)
    del batch[OBS_SCENE_POINT_CLOUD]
    with pytest.raises(ValueError, match=f"missing \\['{OBS_SCENE_POINT_CLOUD}'\\]"):
        policy.forward(batch)


def test_select_action_returns_queued_chunk(policy):
    policy.eval()
    config = policy.config
    observation = {**_observation(), ACTION: torch.zeros(2, STATE_DIM)}
    reference = _clone(observation)
    noise = torch.randn(2, config.horizon, STATE_DIM, generator=torch.Generator().manual_seed(2))

    chunk = policy.predict_action_chunk(
        {
            key: value.unsqueeze(1).expand(-1, config.n_obs_steps, *value.shape[1:])
            for key, value in _observation().items()
        },
        noise=noise,
    )
    assert chunk.shape == (2, config.n_action_steps, STATE_DIM)

    first = policy.select_action(observation, noise=noise)
    assert first.shape == (2, STATE_DIM)
    assert len(policy._queues[OBS_SCENE_POINT_CLOUD]) == config.n_obs_steps
    assert len(policy._queues[ACTION]) == config.n_action_steps - 1
    # A copy-padded history equals the batch-stacked observation: same chunk as predict_action_chunk.
    torch.testing.assert_close(first, chunk[:, 0])
    for _ in range(config.n_action_steps - 1):
        policy.select_action(observation)
    assert len(policy._queues[ACTION]) == 0
    policy.select_action(observation)
    assert len(policy._queues[ACTION]) == config.n_action_steps - 1
    _assert_same(observation, reference)

    policy.reset()
    assert all(len(queue) == 0 for queue in policy._queues.values())


def test_preprocessor_normalises_state_but_not_cloud():
    config = _config()
    preprocessor, postprocessor = make_dp3_pre_post_processors(config, dataset_stats=_stats())
    names = [type(step).__name__ for step in preprocessor.steps]
    assert "DP3PointCloudProcessorStep" in names and names[-1] == "NormalizerProcessorStep"
    observation = _observation(batch_size=1)
    processed = preprocessor(observation)
    torch.testing.assert_close(processed[OBS_SCENE_POINT_CLOUD], observation[OBS_SCENE_POINT_CLOUD])
    # MIN_MAX over [-1, 2] maps x to 2 (x + 1) / 3 - 1.
    torch.testing.assert_close(processed[OBS_STATE], 2 * (observation[OBS_STATE] + 1) / 3 - 1)
    torch.testing.assert_close(postprocessor(torch.zeros(1, STATE_DIM)), torch.full((1, STATE_DIM), 0.5))
    # A single, unbatched observation (a robot's) gets a batch dimension on both keys.
    single = preprocessor({key: value[0] for key, value in observation.items()})
    assert single[OBS_STATE].shape == (1, STATE_DIM)
    assert single[OBS_SCENE_POINT_CLOUD].shape == (1, NUM_POINTS, 3)


def test_point_cloud_step_resamples_stacked_and_unbatched_clouds():
    step = DP3PointCloudProcessorStep(keys=[OBS_SCENE_POINT_CLOUD], num_points=16)
    stacked = step.observation({OBS_SCENE_POINT_CLOUD: torch.rand(2, 3, 40, 3)})
    assert stacked[OBS_SCENE_POINT_CLOUD].shape == (2, 3, 16, 3)
    single = step.observation({OBS_SCENE_POINT_CLOUD: torch.rand(40, 3)})
    assert single[OBS_SCENE_POINT_CLOUD].shape == (1, 16, 3)


def test_factory_builds_processors_with_standard_step_names():
    preprocessor, postprocessor = make_pre_post_processors(_config(), dataset_stats=_stats())
    pre_names = [step.__class__.__name__ for step in preprocessor.steps]
    assert pre_names[0] == "RenameObservationsProcessorStep" and "DeviceProcessorStep" in pre_names
    assert [step.__class__.__name__ for step in postprocessor.steps] == [
        "UnnormalizerProcessorStep",
        "DeviceProcessorStep",
    ]


def test_save_and_load_round_trip_gives_same_actions(policy, tmp_path):
    preprocessor, postprocessor = make_dp3_pre_post_processors(policy.config, dataset_stats=_stats())
    policy.save_pretrained(tmp_path)
    preprocessor.save_pretrained(tmp_path)
    postprocessor.save_pretrained(tmp_path)

    loaded = DP3Policy.from_pretrained(tmp_path)
    # The factory's loading path, as lerobot-eval takes it.
    loaded_pre, loaded_post = make_pre_post_processors(loaded.config, pretrained_path=str(tmp_path))
    assert [type(step) for step in loaded_pre.steps] == [type(step) for step in preprocessor.steps]
    assert loaded.config.input_features == policy.config.input_features
    for key, value in policy.state_dict().items():
        torch.testing.assert_close(loaded.state_dict()[key], value)

    policy.eval()
    noise = torch.randn(1, policy.config.horizon, STATE_DIM, generator=torch.Generator().manual_seed(3))
    actions = []
    for model, pre, post in ((policy, preprocessor, postprocessor), (loaded, loaded_pre, loaded_post)):
        model.reset()
        actions.append(post(model.select_action(pre(_observation(batch_size=1)), noise=noise)))
    torch.testing.assert_close(actions[1], actions[0], rtol=0, atol=0)
