"""Configuration of the object-centric ACT policy (paper sections 3.1-3.3)."""

from dataclasses import dataclass, field

from lerobot.configs import NormalizationMode, PreTrainedConfig
from lerobot.optim import AdamWConfig, CosineDecayWithWarmupSchedulerConfig
from lerobot.utils.constants import ACTION, OBS_STATE

from lerobot_objectcentric.constants import OBS_POINT_CLOUD
from lerobot_objectcentric.geometry import CLOUD_CENTERS

POSE_DIM = 10  # [x, y, z, rot6d (6), gripper width]
CONTACT_SOURCES = ("predicted", "oracle")
CONTACT_POINT_MODES = ("argmax", "topk_mean")
INFERENCE_DTYPES = ("float32", "bfloat16")
DOOR_AXES = "xyz"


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
        use_object_frame: Express state and actions in the contact frame A_t (the method). False = ablation: the
            same network in the base frame (R = I, p* = 0, cloud not centred, so the door's position stays
            visible to the policy).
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
        contact_point_mode: How the PointNet's scores give p* at inference: "topk_mean" (default:
            contact-probability-weighted mean of the `contact_topk` most confident points) or "argmax" (the
            paper, algorithm 3.2 line 6: the most confident point). The frame in training is the mean of the
            labelled points (~3 cm around the grasp point); argmax lands anywhere in that region, the weighted
            mean near its centre: measured on held-out door episodes, 4.8 vs 2.0 cm mean error for the same
            checkpoint (`python -m lerobot_objectcentric.benchmark.contact_error`, README).
        contact_topk: Points averaged by "topk_mean".
        contact_prior_radius: Largest distance [m, at the training doors' size] of a candidate for p* from where
            p* lay in the door frame of the training clouds (`model.reference_contact_point`, a running mean
            over the training batches; an addition to the paper). Candidates farther away are left out, and
            with none within it p* is that place. Centred on its box (`cloud_center`), the labelled p* lies
            within 0.7-2.1 cm of that place on average in every view measured, while a PointNet seeing the
            handle bar end-on (a door turned -30 deg at y > 0) put p* 5-14 cm off on two of four training
            seeds. Made for `cloud_center="box"`: about the centroid, p* moves 8-12 cm with the view. None = no
            prior (the paper); a checkpoint saved before this existed loads with None.
        contact_prior_max_door_scale: The largest door, relative to the training doors, that the contact prior
            allows for when no candidate fits its first reading of the door's size (an addition to the paper).
            That reading (`geometry.height_factors`) takes the extent the image's edge cut least as whole; a low
            camera looking up can cut a door's bottom and its side at once, and then the door read 1.29x too
            small and the prior's place lay 11 cm above the handle. With no candidate near that place, the
            candidates of every size from this one up to the first reading's are kept, each with its own cut
            allowed for, before p* falls back to the place. None = the first reading only.
        contact_min_standoff: Least distance [m] a candidate for p* stands out of the panel's plane (the median
            of the door cloud along the door's normal; an addition to the paper). A handle stands out of its
            door: its labelled points 7.3-9.2 cm in the three random views measured. A PointNet seeing the door from a side no demonstration
            shows marked points of the panel itself (a random draw, n7: all 19-22 confident points within 0.1
            mm of the plane, the handle's 8.5-9.2 cm out of it, p* 23 cm off). Where no point stands that far
            out (the handle hidden), every point stays a candidate. None = no such rule (the paper).
        contact_tracking: Carry p* through occlusions of the handle at inference (`contact_tracking`, an
            addition to the paper): hold the estimate with the most confident points while the door is still,
            move it with the gripper once the gripper has closed on it. With the camera behind the arm (arc
            -30 deg) the arm hides the handle and per-step estimates drift off it (README).
        contact_confidence: Contact probability a point needs to count as confident for the tracker.
        tracking_grasp_width: Gripper opening [m] below which a gripper near p* holds the handle (the bar is
            2.4 cm thick: a gripper closed on it reads 1.4-1.9 cm).
        tracking_attach_radius: Largest distance [m] between the closing gripper and p* that counts as a grasp.
        tracking_empty_width: Gripper opening [m] below which the closed gripper holds nothing (past the
            1.4 cm handle posts): p* is released, so a missed grasp does not drag p* along with the gripper.
        contact_votes: Give the PointNet a vote head (an addition to the paper): every point also regresses the
            offset to the labelled p*, trained on the door points within `vote_radius` of it, and p* at
            inference is the mean of the confident points' votes instead of the points themselves. When the
            arm hides the middle of the handle bar, the visible end still votes for the middle. False = the
            paper's PointNet.
        vote_axes: Door-frame axes, as letters ("x" out of the panel, "y" along its width, "z" up), along which p* takes
            the votes; along the others it takes the confident points themselves. The arm hides part of the bar,
            which runs along y, so only the position along y is biased in the points' mean; across the bar the
            points on it are exact, and there the votes of a door seen from a new angle were 7 cm off ("xyz":
            0/10 at x 0.65, y 0.3, yaw -30, where "y" and the points alone open 10/10; README).
        contact_extent_bound: Keep p*, along `vote_axes`, where the middle of the handle can lie given its
            confident points in this cloud (an addition to the paper): within half the training clouds'
            extent of those points (`model.reference_contact_extent`, a running mean) of both ends of them
            (`geometry.clamp_to_centre_bounds`). The votes are a learned guess, which a new view moved 3-5 cm
            along the bar while the bar itself was in view end to end; its seen ends are not a guess. Where
            the bar is seen whole this pins p* to its middle, where part of it is hidden it leaves the votes
            the room the hidden part allows (README, *Votes that overshoot along the bar*). A checkpoint
            saved before this existed loads with False.
        vote_loss_weight: Weight of the mean vote error [m] in the total loss (100: an error in cm).
        vote_radius: Door points within this distance [m] of the labelled p* train the votes (the 12 cm bar and
            its posts around a grasp point up to 2 cm from the bar's middle).
        door_cut_probability: Chance per training sample that the PointNet sees its door cloud cut as by the
            image's edge (`pointcloud.cut_clouds`): one plane across the door's width and one across its height,
            each from a random end, by a share of the cloud's extent drawn uniformly up to
            `door_cut_max_fraction`, and never nearer to the labelled p* than `vote_radius` (the handle stays
            whole). A cut moves the cloud's box centre, the origin the PointNet reads positions from; the
            training doors are always whole, so without cuts its scores and votes learn where p* lies from that
            centre, and a door cut in a new view moved the confident points and the votes 2-5 cm along the bar
            (README). The CVAE and its frame keep the full cloud. 0 = off (the paper).
        door_cut_max_fraction: Largest share of the cloud's extent along each door axis that a cut removes.
        occlusion_probability: Chance per training sample that the PointNet sees its door cloud with the points
            inside a random sphere removed (`pointcloud.occlude_spheres`), as an arm between camera and handle
            hides them; the CVAE and its frame keep the full cloud. 0 = off (the paper); 0.5 with `contact_votes`
            took the camera turned 30 deg over the arm from 75-80% to 85-100% over four seeds (README).
        occlusion_radius: (min, max) sphere radius [m], drawn uniformly.
        occlusion_spread: Largest offset [m] of the sphere's centre from the labelled p*, per axis, drawn uniformly.
        sparse_cloud_probability: Chance per training sample that the PointNet sees its door cloud thinned to a
            random number of distinct points, uniform in [`sparse_cloud_min_fraction` x N, N], the rest
            repeats (`pointcloud.thin_clouds`): the cloud of a camera that sees the door in few pixels (far or
            high views, where the env fills the cloud by repeats). 0 = off (the paper); 0.5 took two trainings
            from 91.7 / 89.1% to 96.3 / 94.8% over 27 settings, the camera over the arm to 100 (README).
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

    # Object-centric frame and contact point.
    use_object_frame: bool = True
    cloud_center: str = "box"
    scale_invariant_cloud: bool = True
    contact_source: str = "predicted"
    contact_point_mode: str = "topk_mean"
    contact_topk: int = 8
    contact_prior_radius: float | None = 0.08
    contact_prior_max_door_scale: float | None = 1.25
    contact_min_standoff: float | None = 0.03
    contact_tracking: bool = True
    contact_confidence: float = 0.5
    tracking_grasp_width: float = 0.03
    tracking_attach_radius: float = 0.06
    tracking_empty_width: float = 0.005

    contact_votes: bool = True
    vote_axes: str = "y"
    contact_extent_bound: bool = True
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
        if self.contact_prior_radius is not None and not self.contact_prior_radius > 0:
            raise ValueError(
                f"`contact_prior_radius` must be > 0 [m] or None, got {self.contact_prior_radius}."
            )
        if self.contact_prior_max_door_scale is not None and not self.contact_prior_max_door_scale >= 1:
            raise ValueError(
                "`contact_prior_max_door_scale` must be >= 1 (a door at least the training doors' size) or None, "
                f"got {self.contact_prior_max_door_scale}."
            )
        if self.contact_min_standoff is not None and not self.contact_min_standoff > 0:
            raise ValueError(
                f"`contact_min_standoff` must be > 0 [m] or None, got {self.contact_min_standoff}."
            )
        if self.cloud_center not in CLOUD_CENTERS:
            raise ValueError(f"`cloud_center` must be one of {CLOUD_CENTERS}, got {self.cloud_center!r}.")
        if self.contact_point_mode not in CONTACT_POINT_MODES:
            raise ValueError(
                f"`contact_point_mode` must be one of {CONTACT_POINT_MODES}, got {self.contact_point_mode!r}."
            )
        if not 1 <= self.contact_topk <= self.num_points:
            raise ValueError(f"`contact_topk` must be in [1, num_points], got {self.contact_topk}.")
        if not 0.0 < self.contact_confidence < 1.0:
            raise ValueError(f"`contact_confidence` must be in (0, 1), got {self.contact_confidence}.")
        for name in ("tracking_grasp_width", "tracking_attach_radius"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"`{name}` must be > 0 [m], got {getattr(self, name)}.")
        if not 0.0 <= self.tracking_empty_width < self.tracking_grasp_width:
            raise ValueError(
                "`tracking_empty_width` must be in [0, tracking_grasp_width), got "
                f"{self.tracking_empty_width} (tracking_grasp_width {self.tracking_grasp_width})."
            )
        for name in ("vote_loss_weight", "vote_radius", "occlusion_spread"):
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"`{name}` must be >= 0, got {getattr(self, name)}.")
        if not set(self.vote_axes) <= set(DOOR_AXES) or len(set(self.vote_axes)) != len(self.vote_axes):
            raise ValueError(
                f"`vote_axes` must be distinct letters of {DOOR_AXES!r}, got {self.vote_axes!r}."
            )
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
        if (
            self.scheduler_decay_steps is not None
            and not 0 <= self.scheduler_warmup_steps < self.scheduler_decay_steps
        ):
            raise ValueError(
                f"`scheduler_warmup_steps` must be in [0, scheduler_decay_steps={self.scheduler_decay_steps}), "
                f"got {self.scheduler_warmup_steps}."
            )
        if self.dim_model % self.n_heads != 0:
            raise ValueError(
                f"`dim_model` ({self.dim_model}) must be divisible by `n_heads` ({self.n_heads})."
            )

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
