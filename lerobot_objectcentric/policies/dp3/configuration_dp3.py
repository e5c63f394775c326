"""Configuration of the DP3 baseline (Ze et al. 2024, "3D Diffusion Policy"), section 2.2 of the paper."""

from dataclasses import dataclass

from lerobot.configs import PreTrainedConfig
from lerobot.policies.diffusion.configuration_diffusion import DiffusionConfig
from lerobot.utils.constants import ACTION, OBS_STATE

from lerobot_objectcentric.constants import OBS_SCENE_POINT_CLOUD


@PreTrainedConfig.register_subclass("dp3")
@dataclass
class DP3Config(DiffusionConfig):
    """Configuration class for `DP3Policy`: LeRobot's Diffusion Policy conditioned on a point cloud.

    DP3 keeps Diffusion Policy's conditional 1-D U-Net and replaces the image encoder by the DP3 point-cloud
    encoder (`DP3Encoder`) and the raw state by a small state MLP; their features, concatenated over the
    `n_obs_steps` observation steps, are the U-Net's global conditioning. Every field of `DiffusionConfig`
    keeps its meaning; the image fields (`vision_backbone`, `crop_*`, ...) are unused. Defaults follow the
    reference implementation's `dp3.yaml` (github.com/YanjieZe/3D-Diffusion-Policy) except where noted.

    Inputs: `observation.state` (state_dim,) and `point_cloud_key` (num_points, 3) [m]; every other input
    feature of the dataset (images, the cropped `observation.point_cloud`, `observation.contact_label`, ...)
    is dropped from `input_features` by `validate_features`. Output: `action` (action_dim,).

    Args:
        point_cloud_key: Observation key of the point cloud DP3 conditions on. The paper's baseline uses the
            uncropped scene cloud.
        num_points: Points per cloud after the pre-processor's resampling.
        encoder_hidden: Widths of the DP3 encoder's per-point MLP.
        encoder_out_channels: Size of the encoded point-cloud feature.
        state_mlp_dims: Layer widths of the state MLP (ReLU between layers, none after the last); the last
            one is the size of the encoded state.
        n_obs_steps, horizon, n_action_steps: As in `DiffusionConfig`. DP3's `dp3.yaml` uses horizon 4 and
            3 action steps, which LeRobot's U-Net check (horizon a multiple of 2 ** len(down_dims)) rules
            out; horizon 16 with 8 action steps are Diffusion Policy's values.
    """

    # Inputs / output structure.
    n_obs_steps: int = 2
    horizon: int = 16
    n_action_steps: int = 8
    drop_n_last_frames: int = 7  # horizon - n_action_steps - n_obs_steps + 1

    point_cloud_key: str = OBS_SCENE_POINT_CLOUD
    num_points: int = 1024

    # Point-cloud and state encoders.
    encoder_hidden: tuple[int, ...] = (64, 128, 256)
    encoder_out_channels: int = 64
    state_mlp_dims: tuple[int, ...] = (64, 64)

    # No image backbone: nothing to download.
    pretrained_backbone_weights: str | None = None

    # U-Net (dp3.yaml's widths, also LeRobot's Diffusion default).
    down_dims: tuple[int, ...] = (512, 1024, 2048)

    # Noise scheduler: DDIM, 100 training steps, 10 inference steps, predicting the clean sample.
    noise_scheduler_type: str = "DDIM"
    num_train_timesteps: int = 100
    prediction_type: str = "sample"
    num_inference_steps: int | None = 10

    def __post_init__(self):
        super().__post_init__()
        if self.num_points < 1:
            raise ValueError(f"`num_points` must be positive. Got {self.num_points}.")
        if not self.encoder_hidden or min(self.encoder_hidden) < 1:
            raise ValueError(
                f"`encoder_hidden` must be non-empty positive widths. Got {self.encoder_hidden}."
            )
        if self.encoder_out_channels < 1:
            raise ValueError(f"`encoder_out_channels` must be positive. Got {self.encoder_out_channels}.")
        if not self.state_mlp_dims or min(self.state_mlp_dims) < 1:
            raise ValueError(
                f"`state_mlp_dims` must be non-empty positive widths. Got {self.state_mlp_dims}."
            )
        if self.n_action_steps > self.horizon - self.n_obs_steps + 1:
            raise ValueError(
                f"`n_action_steps` ({self.n_action_steps}) must be at most horizon - n_obs_steps + 1 "
                f"({self.horizon - self.n_obs_steps + 1})."
            )

    def validate_features(self) -> None:
        """Check the features DP3 needs and drop every other input from `input_features`.

        `make_policy` fills `input_features` with every observation of the dataset; DP3 uses only the state
        and one point cloud, and keeping images would make LeRobot's Diffusion code build image encoders.
        """
        available = sorted(self.input_features)
        for key in (OBS_STATE, self.point_cloud_key):
            if key not in self.input_features:
                raise ValueError(f"DP3 needs the input feature `{key}`; the input features are {available}.")
        state = self.input_features[OBS_STATE]
        cloud = self.input_features[self.point_cloud_key]
        if len(state.shape) != 1:
            raise ValueError(f"`{OBS_STATE}` must have shape (state_dim,); got {tuple(state.shape)}.")
        if len(cloud.shape) != 2 or cloud.shape[1] != 3:
            raise ValueError(
                f"`{self.point_cloud_key}` must have shape (num_points, 3); got {tuple(cloud.shape)}."
            )
        action = self.action_feature
        if action is None:
            raise ValueError(
                f"DP3 needs the output feature `{ACTION}`; the output features are "
                f"{sorted(self.output_features)}."
            )
        if len(action.shape) != 1:
            raise ValueError(f"`{ACTION}` must have shape (action_dim,); got {tuple(action.shape)}.")
        self.input_features = {OBS_STATE: state, self.point_cloud_key: cloud}
