"""DP3, "3D Diffusion Policy" (Ze et al. 2024, arxiv.org/abs/2403.03954), on LeRobot's Diffusion Policy.

Only the observation encoding differs from `DiffusionPolicy`: a point cloud goes through `DP3Encoder`, the
state through a small MLP, and the concatenated features condition LeRobot's `DiffusionConditionalUnet1d`.
Sampling, the loss and the observation/action queues are LeRobot's.
"""

from collections import deque

import torch
from lerobot.policies.diffusion.modeling_diffusion import (
    DiffusionConditionalUnet1d,
    DiffusionModel,
    DiffusionPolicy,
    _make_noise_scheduler,
)
from lerobot.policies.pretrained import PreTrainedPolicy
from lerobot.utils.constants import ACTION, OBS_ENV_STATE, OBS_STATE
from lerobot.utils.import_utils import require_package
from torch import Tensor, nn

from lerobot_objectcentric.hub.model_card import ObjectCentricModelCardMixin
from lerobot_objectcentric.hub.safety import VerifiedHubLoadMixin
from lerobot_objectcentric.models.dp3_encoder import DP3Encoder

from .configuration_dp3 import DP3Config


def _make_state_mlp(in_dim: int, dims: tuple[int, ...]) -> nn.Sequential:
    """`Linear` layers of widths `dims`, ReLU between them, none after the last (DP3's `create_mlp`)."""
    layers: list[nn.Module] = []
    for i, out_dim in enumerate(dims):
        if i > 0:
            layers.append(nn.ReLU())
        layers.append(nn.Linear(in_dim, out_dim))
        in_dim = out_dim
    return nn.Sequential(*layers)


class DP3Model(DiffusionModel):
    """LeRobot's `DiffusionModel` with DP3's point-cloud and state encoders as global conditioning.

    `DiffusionModel.__init__` sizes and builds its U-Net for raw-state and image conditioning in one go, so
    this class builds its own modules (and the same noise scheduler) instead of calling it; every other
    method (`conditional_sample`, `generate_actions`, `compute_loss`) is inherited.
    """

    def __init__(self, config: DP3Config):
        nn.Module.__init__(self)
        self.config = config

        cloud_channels = config.input_features[config.point_cloud_key].shape[-1]
        self.point_cloud_encoder = DP3Encoder(
            in_channels=cloud_channels, out_channels=config.encoder_out_channels, hidden=config.encoder_hidden
        )
        self.state_encoder = _make_state_mlp(config.robot_state_feature.shape[0], config.state_mlp_dims)
        per_step_dim = config.encoder_out_channels + config.state_mlp_dims[-1]
        self.unet = DiffusionConditionalUnet1d(config, global_cond_dim=per_step_dim * config.n_obs_steps)
        if config.compile_model:
            self.unet = torch.compile(self.unet, mode=config.compile_mode)

        self.noise_scheduler = _make_noise_scheduler(
            config.noise_scheduler_type,
            num_train_timesteps=config.num_train_timesteps,
            beta_start=config.beta_start,
            beta_end=config.beta_end,
            beta_schedule=config.beta_schedule,
            clip_sample=config.clip_sample,
            clip_sample_range=config.clip_sample_range,
            prediction_type=config.prediction_type,
        )
        self.num_inference_steps = config.num_inference_steps or config.num_train_timesteps

    def _prepare_global_conditioning(self, batch: dict[str, Tensor]) -> Tensor:
        """Encode the point cloud and the state of every observation step and concatenate them.

        Args:
            batch: `observation.state` (B, n_obs_steps, state_dim) and the point cloud
                (B, n_obs_steps, num_points, 3) [m].

        Returns:
            (B, n_obs_steps * (encoder_out_channels + state_mlp_dims[-1])) conditioning vector.
        """
        state = batch[OBS_STATE]
        cloud = batch[self.config.point_cloud_key]
        batch_size, n_obs_steps = state.shape[:2]
        cloud_features = self.point_cloud_encoder(cloud.flatten(0, 1)).unflatten(0, (batch_size, n_obs_steps))
        state_features = self.state_encoder(state)  # (B, S, state_mlp_dims[-1])
        # DP3 concatenates [cloud, state] per step, then flattens the steps.
        return torch.cat([cloud_features, state_features], dim=-1).flatten(start_dim=1)

    def compute_loss(self, batch: dict[str, Tensor]) -> Tensor:
        """Diffusion loss of `DiffusionModel.compute_loss`, after checking the inputs DP3 reads.

        Args:
            batch: `observation.state` (B, n_obs_steps, state_dim), the point cloud
                (B, n_obs_steps, num_points, 3), `action` (B, horizon, action_dim) and `action_is_pad`
                (B, horizon).

        Returns:
            Scalar loss.
        """
        missing = [k for k in (OBS_STATE, self.config.point_cloud_key, ACTION) if k not in batch]
        if missing:
            raise ValueError(f"DP3 batch is missing {missing}; it has {sorted(batch)}.")
        # `DiffusionModel.compute_loss` asserts that images or an environment state are present. The cloud is
        # DP3's environment observation: pass it under that key as well (only that assert reads it).
        return super().compute_loss({**batch, OBS_ENV_STATE: batch[self.config.point_cloud_key]})


class DP3Policy(ObjectCentricModelCardMixin, VerifiedHubLoadMixin, DiffusionPolicy):
    """DP3 baseline: LeRobot's `DiffusionPolicy` with `DP3Model` and a point-cloud observation queue."""

    config_class = DP3Config
    name = "dp3"

    def __init__(self, config: DP3Config, **kwargs):
        """
        Args:
            config: Policy configuration; `input_features` and `output_features` must be set.
            kwargs: Ignored (`make_policy` passes `dataset_stats` and `dataset_meta`; normalisation lives in
                the processors).
        """
        require_package("diffusers", extra="diffusion")
        # `DiffusionPolicy.__init__` hard-codes `DiffusionModel`; the rest of its setup is repeated here.
        PreTrainedPolicy.__init__(self, config)
        config.validate_features()
        self.config = config
        self._queues = None
        self.diffusion = DP3Model(config)
        self.reset()

    def reset(self):
        """Clear the observation and action queues, the point cloud's included. Call it on `env.reset()`."""
        super().reset()
        self._queues[self.config.point_cloud_key] = deque(maxlen=self.config.n_obs_steps)

    @torch.no_grad()
    def select_action(self, batch: dict[str, Tensor], noise: Tensor | None = None) -> Tensor:
        """Next action (B, action_dim) from `DiffusionPolicy.select_action`.

        The parent pops `action` from the batch it receives; a shallow copy keeps the caller's dict intact.
        """
        return super().select_action(dict(batch), noise=noise)
