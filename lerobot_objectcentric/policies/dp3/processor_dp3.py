"""Pre- and post-processors of the DP3 baseline (LeRobot's factory finds `make_dp3_pre_post_processors`)."""

from dataclasses import dataclass
from typing import Any

import torch
from lerobot.processor import (
    NormalizerProcessorStep,
    PolicyAction,
    PolicyProcessorPipeline,
    ProcessorStepRegistry,
    make_default_policy_processor_steps,
    make_policy_processor_pipelines,
)
from lerobot.utils.constants import OBS_STATE

from lerobot_objectcentric.processors import PointCloudProcessorStep

from .configuration_dp3 import DP3Config


@ProcessorStepRegistry.register(name="dp3_point_cloud")
@dataclass
class DP3PointCloudProcessorStep(PointCloudProcessorStep):
    """`PointCloudProcessorStep` that also takes clouds with an observation-step dimension.

    DP3's training batches hold `n_obs_steps` clouds per sample, (B, n_obs_steps, N, 3); they are resampled
    as B * n_obs_steps clouds. (N, 3) and (B, N, 3) clouds (inference) go to the parent step unchanged.
    """

    def observation(self, observation: dict[str, Any]) -> dict[str, Any]:
        step_shapes: dict[str, torch.Size] = {}
        for key in self.keys:
            if key in observation and torch.as_tensor(observation[key]).ndim == 4:
                cloud = torch.as_tensor(observation[key])
                step_shapes[key] = cloud.shape[:2]  # (B, n_obs_steps)
                observation[key] = cloud.flatten(0, 1)
        observation = super().observation(observation)
        for key, leading_shape in step_shapes.items():
            observation[key] = observation[key].unflatten(0, leading_shape)
        return observation


def make_dp3_pre_post_processors(
    config: DP3Config,
    dataset_stats: dict[str, dict[str, torch.Tensor]] | None = None,
) -> tuple[
    PolicyProcessorPipeline[dict[str, Any], dict[str, Any]],
    PolicyProcessorPipeline[PolicyAction, PolicyAction],
]:
    """Build DP3's processors: LeRobot's standard steps, with the point cloud left unnormalised.

    Pre-processor: rename observations, add a batch dimension, resample the point cloud to
    `config.num_points` (a pass-through for dataset batches already of that size), move to `config.device`,
    normalise `observation.state` and `action` (MIN_MAX by default). Post-processor: unnormalise the action,
    move it to the CPU. DP3 feeds the cloud to its encoder in metres, as the reference implementation does,
    so only the state is normalised among the observations.

    Args:
        config: DP3 configuration (its `input_features` are reduced to what DP3 reads).
        dataset_stats: Per-feature statistics for (un)normalisation.

    Returns:
        The pre-processor and the post-processor pipelines.
    """
    config.validate_features()
    steps = make_default_policy_processor_steps(config, dataset_stats)
    normalize = NormalizerProcessorStep(
        features={**config.input_features, **config.output_features},
        norm_map=config.normalization_mapping,
        stats=dataset_stats,
        normalize_observation_keys={OBS_STATE},
    )
    # Uncropped, as the paper's DP3 baseline.
    resample = DP3PointCloudProcessorStep(keys=[config.point_cloud_key], num_points=config.num_points)
    return make_policy_processor_pipelines(
        input_steps=[steps.rename_observations, steps.add_batch_dim, resample, steps.to_device, normalize],
        output_steps=[steps.unnormalize, steps.to_cpu],
    )
