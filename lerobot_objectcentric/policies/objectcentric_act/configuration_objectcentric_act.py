"""Configuration of the object-centric ACT policy (paper sections 3.1-3.3)."""

from dataclasses import dataclass, field, fields
from typing import Any

from lerobot.configs import NormalizationMode, PreTrainedConfig
from lerobot.optim import AdamWConfig, CosineDecayWithWarmupSchedulerConfig
from lerobot.utils.constants import ACTION, OBS_STATE

from lerobot_objectcentric.constants import OBS_POINT_CLOUD
from lerobot_objectcentric.contact.config import ContactPointConfig
from lerobot_objectcentric.geometry import CLOUD_CENTERS
from lerobot_objectcentric.policies.objectcentric_act.checkpoint_format import CHECKPOINT_FORMAT
from lerobot_objectcentric.processor_depth_to_cloud import DepthToCloudProcessorStep

POSE_DIM = 10  # [x, y, z, rot6d (6), gripper width]
CONTACT_SOURCES = ("predicted", "oracle")
INFERENCE_DTYPES = ("float32", "bfloat16")
# The rule that fits the object frame R on the cloud: the door world's (`geometry.door_rotation_from_points`) or the
# general one for other articulated objects (`object_frame.object_rotation_from_points`, MetaWorld).
OBJECT_FRAMES = ("door", "object")
CONTACT = ContactPointConfig()  # the contact-point estimator's defaults


@PreTrainedConfig.register_subclass("objectcentric_act")
@dataclass
class ObjectCentricACTConfig(PreTrainedConfig):
    """Configuration of `ObjectCentricACTPolicy`: PointNet contact segmentation + DP3 cloud encoder + ACT CVAE,
    predicting end-effector pose chunks in the contact frame A_t.

    Defaults are the paper's (ACT's where the paper follows ACT). Inputs: `observation.point_cloud` (N, 3) of the
    door in the base frame and `observation.state` (10,) pose vector; `observation.contact_label` (N,) in
    training (and at inference with `contact_source="oracle"`). Output: `action` (10,) pose vector. Other
    dataset features (images, scene cloud) are ignored.

    Args:
        n_obs_steps: Observation steps per prediction; only 1 is supported.
        chunk_size: Actions predicted per chunk (k; paper 100).
        n_action_steps: Actions executed from each chunk before predicting again (paper: k, open loop).
        normalization_mapping: LeRobot normaliser modes per feature type. All IDENTITY: the frame transforms
            happen inside the policy, after the normaliser, and the contact-frame quantities are metric and O(1);
            the loss weights `lambda_*` balance them instead.
        num_points: Points per cloud after the point-cloud processor step (paper 1024).
        crop_box: Optional workspace crop of the incoming cloud, [[x_min, y_min, z_min], [x_max, y_max, z_max]]
            [m] in the base frame, applied by the point-cloud step before sampling; None = no crop.
        depth_to_cloud: Settings (keyword arguments) of the `objectcentric_depth_to_cloud` step
            (`processor_depth_to_cloud.DepthToCloudProcessorStep`: camera intrinsics and pose, arm, crop box),
            which then makes `observation.point_cloud` from a depth image and the arm's joint positions at the
            start of the pre-processor, as `cloud_source="crop"` does inside the door env: a real robot's
            sensing, saved with the checkpoint. None (default) = the cloud comes with the observation.
        use_object_frame: Express state and actions in the contact frame A_t (the method). False = ablation: the
            same network in the base frame (R = I, p* = 0, cloud not centred, so the door's position stays
            visible to the policy).
        object_frame: The rule that fits the frame's rotation R on the cloud: "door" (default, the door world's:
            X the panel's normal signed by its handle) or "object" (`object_frame.object_rotation_from_points`:
            X the axis of the cloud's footprint rectangle that faces the robot's base; MetaWorld's objects, where the
            door rule's face fit picks a side face or the lever). A checkpoint saved before this existed loads
            with "door".
        cloud_center: What the door cloud is centred on in the door frame, for the PointNet and the DP3 encoder
            (`geometry.cloud_centers`): "box" (default, an addition to the paper), the centre of its oriented
            bounding box, or "centroid" (the paper's). The centroid moves with where the camera's pixels fall
            on the door: seen turned away (yaw -30 at y > 0) or from the side, the handle lay 8-12 cm lower
            relative to it than in training, and the PointNet of two of four training seeds put p* 5-14 cm
            off there. A checkpoint whose saved config has no `cloud_center` loads with "centroid".
        scale_invariant_cloud: Scale the cloud the DP3 encoder sees to the size of the training doors (an
            addition to the paper; `model.reference_door_height` and `model.reference_door_width`, running means
            over the training batches; a door cut off by the image's edge is sized by the extent cut least).
            The CVAE reads how far the door has opened off the shape of that cloud, and trained on one door
            size it read a larger door as further open: it stopped pulling at 35-36 deg at `door_scale=1.2`
            against 44-45 at 1.0 (the expert stops at 45). State, actions and the PointNet stay in metres. A
            checkpoint saved before this existed has no reference height and loads with False.
        contact_source: Where p* comes from at inference: "predicted" (the PointNet, algorithm 3.2) or "oracle"
            (`observation.contact_label`, needs the env's `obs_contact_label=True`). Training always uses labels.
        contact_point_mode, contact_topk, contact_prior_radius, contact_prior_max_door_scale,
        contact_min_standoff, contact_tracking, contact_confidence, tracking_grasp_width,
        tracking_attach_radius, tracking_empty_width, vote_axes, contact_extent_bound: The contact-point
            estimator's settings (how p* is taken from the PointNet's scores and votes at inference), documented
            with their ranges and defaults in `lerobot_objectcentric.contact.ContactPointConfig`, which checks
            them. Flat here, under the same names, so that `--policy.contact_prior_radius=...`, the presets and
            saved configs keep their spellings. A checkpoint saved before the prior or the bound existed loads
            without it (`checkpoint_format`). `tracking_empty_width` and `tracking_grasp_width` left unset
            (None) take the band of the dataset's gripper when the policy is made (`apply_gripper_band`), and
            a checkpoint stores the numbers: one trained before that keeps the 2F-85's 0.005 / 0.03.
        contact_votes: Give the PointNet a vote head (an addition to the paper): every point also regresses the
            offset to the labelled p*, trained on the door points within `vote_radius` of it, and p* at
            inference is the mean of the confident points' votes instead of the points themselves. When the
            arm hides the middle of the handle bar, the visible end still votes for the middle. False = the
            paper's PointNet.
        vote_loss_weight: Weight of the mean vote error [m] in the total loss (100: an error in cm).
        vote_radius: Door points within this distance [m] of the labelled p* train the votes (the 12 cm bar and
            its posts around a grasp point up to 2 cm from the bar's middle).
        door_cut_probability: Chance per training sample that the PointNet sees its door cloud cut as by the
            image's edge (`augmentation.cut_door`): one plane across the door's width and one across its height,
            each from a random end, by a share of the cloud's extent drawn uniformly up to
            `door_cut_max_fraction`, and never nearer to the labelled p* than `vote_radius` (the handle stays
            whole). A cut moves the cloud's box centre, the origin the PointNet reads positions from; the
            training doors are always whole, so without cuts its scores and votes learn where p* lies from that
            centre, and a door cut in a new view moved the confident points and the votes 2-5 cm along the bar
            (docs/experiments.md). The CVAE and its frame keep the full cloud. 0 = off (the paper).
        door_cut_max_fraction: Largest share of the cloud's extent along each door axis that a cut removes.
        occlusion_probability: Chance per training sample that the PointNet sees its door cloud with the points
            inside a random sphere removed (`augmentation.occlude_spheres`), as an arm between camera and handle
            hides them; the CVAE and its frame keep the full cloud. 0 = off (the paper); 0.5 with `contact_votes`
            took the camera turned 30 deg over the arm from 75-80% to 85-100% over four seeds
            (docs/experiments.md).
        occlusion_radius: (min, max) sphere radius [m], drawn uniformly.
        occlusion_spread: Largest offset [m] of the sphere's centre from the labelled p*, per axis, drawn uniformly.
        sparse_cloud_probability: Chance per training sample that the PointNet sees its door cloud thinned to a
            random number of distinct points, uniform in [`sparse_cloud_min_fraction` x N, N], the rest
            repeats (`augmentation.thin_clouds`): the cloud of a camera that sees the door in few pixels (far or
            high views, where the env fills the cloud by repeats). 0 = off (the paper); 0.5 took two trainings
            from 91.7 / 89.1% to 96.3 / 94.8% over 27 settings, the camera over the arm to 100
            (docs/experiments.md).
        sparse_cloud_min_fraction: Smallest share of its N points a thinned cloud keeps distinct.
        pointnet_widths: PointNet trunk widths (paper 64-128-512-2048); the first is the feature-transformed
            per-point feature, the last the global feature.
        pointnet_head_widths: PointNet segmentation-head widths before the 2-class output (Qi et al. 2017).
        pointnet_input_transform: Use the 3x3 input T-Net.
        feature_transform_reg_weight: Weight of ||I - A A^T||^2 (paper 0.001).
        segmentation_loss_weight: Weight of the segmentation loss in the total loss. It only reaches the PointNet
            (the frame in training comes from labels), so it sets the PointNet's loss scale, not a trade-off.
        contact_class_weight: NLL weight of the contact class relative to non-contact (1.0). None = per-batch
            inverse class frequency (balanced: each class contributes half of the loss), which adapts to the
            contact-region size; ~30 contact points among 1024 would otherwise let "all non-contact" reach
            97% accuracy.
        dp3_hidden: DP3 encoder per-point MLP widths (paper 64-128-256).
        dp3_out_channels: DP3 cloud feature size (paper 64).
        pre_norm, dim_model, n_heads, dim_feedforward, feedforward_activation, n_encoder_layers,
        n_decoder_layers, latent_dim, n_vae_encoder_layers, dropout, kl_weight, temporal_ensemble_coeff:
            As in LeRobot's `ACTConfig` (same names: `ACTEncoder`/`ACTDecoder` read them from this config).
            `kl_weight` is the paper's beta.
        inference_dtype: Precision of the networks when predicting a chunk: "float32", or "bfloat16" (the
            PointNet, DP3 encoder and transformer under `torch.autocast`; the door fit, p* and the frame
            transforms stay float32). On CPUs with AMX / AVX-512 bf16 it is about 1.6x faster; elsewhere it
            is emulated and several times slower (a warning says so). Measure the success rate before
            relying on it. Training always runs in float32.
        lambda_position, lambda_rotation, lambda_width: lambda_p, lambda_r, lambda_w of algorithm 3.1. The paper
            balances the three MSE terms "at one tenth of training"; without a finished run to read that off,
            the defaults are ~1 / variance of each component in the contact frame on recorded door
            demonstrations (`lerobot-door-record`, variation 1: per-dimension variances of p^A 2.5e-3 m^2,
            rot6d^A 1.6e-3, w 1.8e-3 m^2 -> 400, 600, 500), so each term is an MSE in units of its spread, as
            ACT's mean-std normalised targets are, and beta keeps ACT's meaning.
        optimizer_lr: AdamW learning rate of the CVAE and DP3 encoder (ACT: 1e-5).
        optimizer_weight_decay: AdamW weight decay (ACT: 1e-4).
        optimizer_lr_segmentation: Learning rate of the PointNet (Qi et al. 2017: 1e-3; the paper trains it
            separately and does not give one).
        scheduler_decay_steps: None = constant learning rates (ACT's preset). Else a linear warm-up over
            `scheduler_warmup_steps` and a cosine decay to `scheduler_decay_lr / optimizer_lr` of each group's
            rate at this step (LeRobot's `CosineDecayWithWarmupSchedulerConfig`, which shortens the schedule
            to fit a shorter run). The `cpu` preset uses it: with a high constant rate the final checkpoint of
            a short run lands wherever the last noisy steps left it.
        scheduler_warmup_steps, scheduler_decay_lr: See `scheduler_decay_steps`.
        checkpoint_format: Format of the checkpoint this config is saved with (`checkpoint_format`): set by
            the code, not a setting. A loaded checkpoint of an older format keeps its number.
    """

    # Input / output structure.
    n_obs_steps: int = 1
    chunk_size: int = 100
    n_action_steps: int = 100
    normalization_mapping: dict[str, NormalizationMode] = field(
        default_factory=lambda: {
            "VISUAL": NormalizationMode.IDENTITY,
            "STATE": NormalizationMode.IDENTITY,
            "ACTION": NormalizationMode.IDENTITY,
        }
    )

    # Point cloud (pre-processor).
    num_points: int = 1024
    crop_box: list[list[float]] | None = None
    depth_to_cloud: dict[str, Any] | None = None

    # Object-centric frame and contact point.
    use_object_frame: bool = True
    object_frame: str = "door"
    cloud_center: str = "box"
    scale_invariant_cloud: bool = True
    contact_source: str = "predicted"
    contact_point_mode: str = CONTACT.contact_point_mode
    contact_topk: int = CONTACT.contact_topk
    contact_prior_radius: float | None = CONTACT.contact_prior_radius
    contact_prior_max_door_scale: float | None = CONTACT.contact_prior_max_door_scale
    contact_min_standoff: float | None = CONTACT.contact_min_standoff
    contact_tracking: bool = CONTACT.contact_tracking
    contact_confidence: float = CONTACT.contact_confidence
    tracking_grasp_width: float | None = CONTACT.tracking_grasp_width
    tracking_attach_radius: float = CONTACT.tracking_attach_radius
    tracking_empty_width: float | None = CONTACT.tracking_empty_width

    contact_votes: bool = True
    vote_axes: str = CONTACT.vote_axes
    contact_extent_bound: bool = CONTACT.contact_extent_bound
    vote_loss_weight: float = 100.0
    vote_radius: float = 0.12
    door_cut_probability: float = 0.5
    door_cut_max_fraction: float = 0.3
    occlusion_probability: float = 0.5
    occlusion_radius: tuple[float, float] = (0.03, 0.08)
    occlusion_spread: float = 0.06
    sparse_cloud_probability: float = 0.5
    sparse_cloud_min_fraction: float = 0.25

    # PointNet contact segmentation.
    pointnet_widths: tuple[int, ...] = (64, 128, 512, 2048)
    pointnet_head_widths: tuple[int, ...] = (512, 256, 128)
    pointnet_input_transform: bool = True
    feature_transform_reg_weight: float = 0.001
    segmentation_loss_weight: float = 1.0
    contact_class_weight: float | None = None

    # DP3 point-cloud encoder.
    dp3_hidden: tuple[int, ...] = (64, 128, 256)
    dp3_out_channels: int = 64

    # Transformer layers (names as in ACTConfig).
    pre_norm: bool = False
    dim_model: int = 512
    n_heads: int = 8
    dim_feedforward: int = 3200
    feedforward_activation: str = "relu"
    n_encoder_layers: int = 4
    # Note: Although the original ACT implementation has 7 for `n_decoder_layers`, there is a bug in the code
    # that means only the first layer is used; LeRobot matches it with 1, and so do we.
    # See https://github.com/tonyzhaozh/act/issues/25#issue-2258740521.
    n_decoder_layers: int = 1
    # VAE.
    latent_dim: int = 32
    n_vae_encoder_layers: int = 4

    # Inference.
    # None = open-loop chunks (algorithm 3.2). ACT's value when ensembling is 0.01 (needs n_action_steps=1).
    temporal_ensemble_coeff: float | None = None
    inference_dtype: str = "float32"

    # Training and loss computation.
    dropout: float = 0.1
    kl_weight: float = 10.0
    lambda_position: float = 400.0
    lambda_rotation: float = 600.0
    lambda_width: float = 500.0

    # Training preset.
    optimizer_lr: float = 1e-5
    optimizer_weight_decay: float = 1e-4
    optimizer_lr_segmentation: float = 1e-3
    scheduler_decay_steps: int | None = None
    scheduler_warmup_steps: int = 0
    scheduler_decay_lr: float = 1e-5

    checkpoint_format: int = CHECKPOINT_FORMAT

    def __post_init__(self):
        super().__post_init__()
        if self.temporal_ensemble_coeff is not None and self.n_action_steps > 1:
            raise NotImplementedError(
                "`n_action_steps` must be 1 when using temporal ensembling (the policy is queried every step), "
                f"got n_action_steps={self.n_action_steps}."
            )
        if not 1 <= self.n_action_steps <= self.chunk_size:
            raise ValueError(
                f"`n_action_steps` must be in [1, chunk_size={self.chunk_size}], got {self.n_action_steps}."
            )
        if self.n_obs_steps != 1:
            raise ValueError(f"Only one observation step is supported, got n_obs_steps={self.n_obs_steps}.")
        if self.contact_source not in CONTACT_SOURCES:
            raise ValueError(
                f"`contact_source` must be one of {CONTACT_SOURCES}, got {self.contact_source!r}."
            )
        if self.inference_dtype not in INFERENCE_DTYPES:
            raise ValueError(
                f"`inference_dtype` must be one of {INFERENCE_DTYPES}, got {self.inference_dtype!r}."
            )
        if self.object_frame not in OBJECT_FRAMES:
            raise ValueError(f"`object_frame` must be one of {OBJECT_FRAMES}, got {self.object_frame!r}.")
        if self.cloud_center not in CLOUD_CENTERS:
            raise ValueError(f"`cloud_center` must be one of {CLOUD_CENTERS}, got {self.cloud_center!r}.")
        ContactPointConfig.of(self)  # checks the contact-point estimator's settings
        if not 1 <= self.contact_topk <= self.num_points:
            raise ValueError(f"`contact_topk` must be in [1, num_points], got {self.contact_topk}.")
        for name in ("vote_loss_weight", "vote_radius", "occlusion_spread"):
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"`{name}` must be >= 0, got {getattr(self, name)}.")
        if not 0.0 <= self.door_cut_probability <= 1.0:
            raise ValueError(f"`door_cut_probability` must be in [0, 1], got {self.door_cut_probability}.")
        if not 0.0 <= self.door_cut_max_fraction < 1.0:
            raise ValueError(f"`door_cut_max_fraction` must be in [0, 1), got {self.door_cut_max_fraction}.")
        if not 0.0 <= self.occlusion_probability <= 1.0:
            raise ValueError(f"`occlusion_probability` must be in [0, 1], got {self.occlusion_probability}.")
        if not 0.0 <= self.sparse_cloud_probability <= 1.0:
            raise ValueError(
                f"`sparse_cloud_probability` must be in [0, 1], got {self.sparse_cloud_probability}."
            )
        if not 0.0 < self.sparse_cloud_min_fraction <= 1.0:
            raise ValueError(
                f"`sparse_cloud_min_fraction` must be in (0, 1], got {self.sparse_cloud_min_fraction}."
            )
        if len(self.occlusion_radius) != 2 or not 0.0 <= self.occlusion_radius[0] <= self.occlusion_radius[1]:
            raise ValueError(
                f"`occlusion_radius` must be (min, max) with 0 <= min <= max [m], got {self.occlusion_radius}."
            )
        if self.crop_box is not None and [len(corner) for corner in self.crop_box] != [3, 3]:
            raise ValueError(
                f"`crop_box` must be [[x_min, y_min, z_min], [x_max, y_max, z_max]], got {self.crop_box}."
            )
        if self.depth_to_cloud is not None:
            known = {f.name for f in fields(DepthToCloudProcessorStep)}
            if unknown := sorted(set(self.depth_to_cloud) - known):
                raise ValueError(
                    f"`depth_to_cloud` has unknown settings {unknown}; the step takes {sorted(known)}."
                )
        if (
            self.scheduler_decay_steps is not None
            and not 0 <= self.scheduler_warmup_steps < self.scheduler_decay_steps
        ):
            raise ValueError(
                f"`scheduler_warmup_steps` must be in [0, scheduler_decay_steps={self.scheduler_decay_steps}), "
                f"got {self.scheduler_warmup_steps}."
            )
        if not 0 <= self.checkpoint_format <= CHECKPOINT_FORMAT:
            raise ValueError(
                f"`checkpoint_format` must be in [0, {CHECKPOINT_FORMAT}], got {self.checkpoint_format}."
            )
        if self.dim_model % self.n_heads != 0:
            raise ValueError(
                f"`dim_model` ({self.dim_model}) must be divisible by `n_heads` ({self.n_heads})."
            )

    def apply_gripper_band(self, robot_type: str | None) -> None:
        """Set the tracker's band widths left unset (None) to the band of `robot_type`'s gripper (a dataset's
        `robot_type`, `contact.gripper.GRIPPER_BANDS`; None: the 2F-85's). Explicit widths stay."""
        band = ContactPointConfig.of(self).tracking_band(robot_type)
        self.tracking_empty_width, self.tracking_grasp_width = band.empty_width, band.grasp_width

    def get_optimizer_preset(self) -> AdamWConfig:
        return AdamWConfig(lr=self.optimizer_lr, weight_decay=self.optimizer_weight_decay)

    def get_scheduler_preset(self) -> CosineDecayWithWarmupSchedulerConfig | None:
        if self.scheduler_decay_steps is None:
            return None
        return CosineDecayWithWarmupSchedulerConfig(
            num_warmup_steps=self.scheduler_warmup_steps,
            num_decay_steps=self.scheduler_decay_steps,
            peak_lr=self.optimizer_lr,
            decay_lr=self.scheduler_decay_lr,
        )

    def validate_features(self) -> None:
        """Check the features this policy needs, with errors naming the key and what was received."""
        inputs = self.input_features or {}
        if OBS_POINT_CLOUD not in inputs:
            raise ValueError(
                f"objectcentric_act needs the input feature '{OBS_POINT_CLOUD}' (N, 3) (the door's point cloud); "
                f"got input features {sorted(inputs)}."
            )
        cloud_shape = tuple(inputs[OBS_POINT_CLOUD].shape)
        if len(cloud_shape) != 2 or cloud_shape[-1] != 3:
            raise ValueError(f"'{OBS_POINT_CLOUD}' must have shape (N, 3), got {cloud_shape}.")
        if OBS_STATE not in inputs:
            raise ValueError(
                f"objectcentric_act needs the input feature '{OBS_STATE}' ({POSE_DIM},) (end-effector pose "
                f"vector); got input features {sorted(inputs)}."
            )
        state_shape = tuple(inputs[OBS_STATE].shape)
        if state_shape != (POSE_DIM,):
            raise ValueError(
                f"'{OBS_STATE}' must have shape ({POSE_DIM},) [x, y, z, rot6d, width], got {state_shape}."
            )
        outputs = self.output_features or {}
        if ACTION not in outputs:
            raise ValueError(f"objectcentric_act needs the output feature '{ACTION}'; got {sorted(outputs)}.")
        action_shape = tuple(outputs[ACTION].shape)
        if action_shape != (POSE_DIM,):
            raise ValueError(
                f"'{ACTION}' must have shape ({POSE_DIM},) [x, y, z, rot6d, width], got {action_shape}."
            )

    @property
    def observation_delta_indices(self) -> None:
        return None

    @property
    def action_delta_indices(self) -> list:
        return list(range(self.chunk_size))

    @property
    def reward_delta_indices(self) -> None:
        return None
