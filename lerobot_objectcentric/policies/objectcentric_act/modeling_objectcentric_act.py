"""Object-centric ACT policy (paper sections 3.1-3.3, algorithms 3.1 and 3.2).

A PointNet segments the door cloud into contact / non-contact points; the contact point p* (`contact`: the
estimator that takes it from the PointNet's scores and votes) and the door rotation R (world-to-door, fitted
on the door cloud when a chunk is predicted) define the contact frame A_t. State and action chunks are
expressed in A_t, the cloud is normalised by R about its centre (`cloud_center`) and encoded by a DP3 encoder,
and an ACT-style CVAE predicts a chunk of k poses in A_t that goes back to the base frame with the (R, p*) of
the observation it was predicted from. The PointNet trains on augmented clouds (`augmentation`).

The frame transforms live here, not in processor steps: at inference p* comes from this policy's own PointNet,
and only the policy knows which queued action came from which chunk (the door turns while it opens, so the
current frame would be the wrong one for older actions).
"""

from collections import deque
from itertools import chain

import torch
from lerobot.policies.act.modeling_act import (
    ACTDecoder,
    ACTEncoder,
    ACTTemporalEnsembler,
    create_sinusoidal_pos_embedding,
)
from lerobot.policies.pretrained import PreTrainedPolicy
from lerobot.utils.constants import ACTION, OBS_STATE
from torch import Tensor, nn

from lerobot_objectcentric.constants import OBS_POINT_CLOUD
from lerobot_objectcentric.contact.estimator import ContactEvidence, ContactPointEstimator
from lerobot_objectcentric.contact.rules import contact_point_from_labels
from lerobot_objectcentric.contact.tracking import ContactTrack
from lerobot_objectcentric.geometry import (
    door_rotations,
    normalize_cloud,
    pose_from_contact_frame,
    pose_to_contact_frame,
)
from lerobot_objectcentric.hub.model_card import ObjectCentricModelCardMixin
from lerobot_objectcentric.hub.safety import VerifiedHubLoadMixin
from lerobot_objectcentric.models.dp3_encoder import DP3Encoder
from lerobot_objectcentric.models.pointnet import PointNetSegmentation
from lerobot_objectcentric.object_frame import object_rotations
from lerobot_objectcentric.policies.objectcentric_act.bfloat16 import Bfloat16InferenceMixin
from lerobot_objectcentric.policies.objectcentric_act.checkpoint_format import apply_checkpoint_format
from lerobot_objectcentric.policies.objectcentric_act.configuration_objectcentric_act import (
    POSE_DIM,
    ObjectCentricACTConfig,
)
from lerobot_objectcentric.policies.objectcentric_act.pointnet_training import (
    contact_labels,
    segmentation_loss,
    update_references,
)

SEGMENTATION_PREFIX = "model.segmentation."


class ObjectCentricACTPolicy(
    ObjectCentricModelCardMixin, VerifiedHubLoadMixin, Bfloat16InferenceMixin, PreTrainedPolicy
):
    """Object-centric imitation policy for articulated-object manipulation (door opening)."""

    config_class = ObjectCentricACTConfig
    name = "objectcentric_act"

    def __init__(self, config: ObjectCentricACTConfig, **kwargs):
        """
        Args:
            config: Policy configuration; its features must pass `validate_features()`.
            **kwargs: LeRobot's factory passes `dataset_stats` (ignored: the normaliser lives in the processors)
                and, when it makes the policy from a dataset, `dataset_meta`: its `robot_type` names the
                gripper whose band the contact tracker takes where `tracking_*_width` are unset
                (`ObjectCentricACTConfig.apply_gripper_band`).
        """
        super().__init__(config)
        config.validate_features()
        config.apply_gripper_band(getattr(kwargs.get("dataset_meta"), "robot_type", None))
        self.config = config
        self.model = ObjectCentricACT(config)
        # p* from the PointNet's output (the contact-error benchmark and the visualiser use this one too).
        self.contact_estimator = ContactPointEstimator(config, self.model)
        self._bfloat16_cache: tuple[tuple, dict[str, Tensor]] | None = None  # see `_bfloat16_weights`
        self._bfloat16_checked = False  # see `_warn_if_bfloat16_is_emulated`
        if config.temporal_ensemble_coeff is not None:
            self.temporal_ensembler = ACTTemporalEnsembler(config.temporal_ensemble_coeff, config.chunk_size)
        self.reset()

    @classmethod
    def _load_as_safetensor(
        cls, model: "ObjectCentricACTPolicy", model_file: str, map_location: str, strict: bool
    ):
        """Load the weights as what they were trained as: `checkpoint_format.apply_checkpoint_format` first."""
        apply_checkpoint_format(model, model_file)
        return super()._load_as_safetensor(model, model_file, map_location, strict)

    def get_optim_params(self) -> list[dict]:
        """Two parameter groups: the PointNet at its own learning rate (it has its own loss), the rest."""
        named = [(n, p) for n, p in self.named_parameters() if p.requires_grad]
        return [
            {"params": [p for n, p in named if not n.startswith(SEGMENTATION_PREFIX)]},
            {
                "params": [p for n, p in named if n.startswith(SEGMENTATION_PREFIX)],
                "lr": self.config.optimizer_lr_segmentation,
            },
        ]

    def reset(self):
        """Clear the action queue (or the temporal ensemble) and the tracked p*; call at every env reset."""
        self._contact_track: ContactTrack | None = None
        if self.config.temporal_ensemble_coeff is not None:
            self.temporal_ensembler.reset()
        else:
            self._action_queue = deque(maxlen=self.config.n_action_steps)

    @torch.no_grad()
    def select_action(self, batch: dict[str, Tensor], **kwargs) -> Tensor:
        """Return the next base-frame action (B, 10), predicting a new chunk every `n_action_steps` steps.

        Queued actions were converted to the base frame with the frame of the observation they were predicted
        from (algorithm 3.2, lines 10-11), so later observations do not change them.
        """
        if self.config.temporal_ensemble_coeff is not None:
            return self.temporal_ensembler.update(self.predict_action_chunk(batch))
        if len(self._action_queue) == 0:
            actions = self.predict_action_chunk(batch)[:, : self.config.n_action_steps]
            # (B, n_action_steps, 10) -> queue of n_action_steps tensors (B, 10).
            self._action_queue.extend(actions.transpose(0, 1))
        return self._action_queue.popleft()

    @torch.no_grad()
    def predict_action_chunk(self, batch: dict[str, Tensor], **kwargs) -> Tensor:
        """Predict a chunk of base-frame actions (B, chunk_size, 10) with z = 0 (algorithm 3.2, lines 5-10)."""
        self._eval_mode()
        points = batch[OBS_POINT_CLOUD]
        rotation = self.door_rotation(batch)
        normalized = self._normalize(points, rotation)
        if self.config.use_object_frame:
            contact_point = self._contact_point(batch, normalized, rotation, track=True)
        else:
            contact_point = points.new_zeros(points.shape[0], 3)
        state = pose_to_contact_frame(batch[OBS_STATE], rotation, contact_point)
        actions = self._infer("", state, self._encoder_cloud(points, normalized))[0].float()
        return pose_from_contact_frame(actions, rotation, contact_point)

    @torch.no_grad()
    def predict_contact_point(
        self, batch: dict[str, Tensor], mode: str | None = None, evidence: ContactEvidence | None = None
    ) -> Tensor:
        """Contact point p* (B, 3) in the base frame of this observation alone: from labels with
        `contact_source="oracle"`, else `contact_estimator.estimate` by `mode` (default `contact_point_mode`;
        algorithm 3.2, line 6) on `evidence` (default: `contact_evidence(batch)`). Chunks use the tracked p*
        (`contact_tracking`), which also depends on earlier steps."""
        self._eval_mode()
        if self.config.contact_source == "oracle":
            return contact_point_from_labels(batch[OBS_POINT_CLOUD], contact_labels(batch))
        if evidence is None:
            evidence = self.contact_evidence(batch)
        return self.contact_estimator.estimate(evidence, mode)

    @property
    def tracked_contact_point(self) -> Tensor | None:
        """The tracked p* (B, 3) the last chunk used (`contact_tracking`), or None before the first chunk of
        an episode and without tracking."""
        return None if self._contact_track is None else self._contact_track.point

    @torch.no_grad()
    def contact_evidence(self, batch: dict[str, Tensor]) -> ContactEvidence:
        """The batch's door cloud, its door frame and the PointNet's scores and votes on it: what
        `contact_estimator` takes p* from."""
        self._eval_mode()
        points = batch[OBS_POINT_CLOUD]
        rotation = self.door_rotation(batch)
        return self._evidence(points, self._normalize(points, rotation), rotation)

    @torch.no_grad()
    def contact_scores(self, batch: dict[str, Tensor]) -> Tensor:
        """Per-point contact log-probabilities (B, N) of the PointNet on the door-normalised cloud (before the
        contact prior, which `contact_candidates` applies)."""
        return self.contact_evidence(batch).scores

    @torch.no_grad()
    def contact_candidates(self, batch: dict[str, Tensor]) -> tuple[Tensor, Tensor]:
        """The scores (B, N) and base-frame points (B, N, 3) that p* is taken from at inference
        (`ContactPointEstimator.candidates`: votes, panel standoff, contact prior); the extent bound then moves
        that p* (`predict_contact_point` gives the result)."""
        return self.contact_estimator.candidates(self.contact_evidence(batch))

    def _eval_mode(self) -> None:
        """`self.eval()` when some module is in training mode (lerobot-train evaluates between updates).

        The check is cheaper than the call: `eval()` sets the flag on every module, 1.2 ms for the cpu
        preset, which with temporal ensembling predicts a chunk at every control step.
        """
        if any(module.training for module in self.modules()):
            self.eval()

    def door_rotation(self, batch: dict[str, Tensor]) -> Tensor:
        """World-to-door rotation R (B, 3, 3) fitted on the batch's door cloud (`geometry.door_rotations`);
        the identity for the base-frame ablation.

        Fitted here, when a chunk is predicted, and not in the pre-processor: the fit costs about 1 ms per
        cloud, and the pre-processor runs on every control step, also those served from the action queue.
        """
        points = batch[OBS_POINT_CLOUD]
        if not self.config.use_object_frame:
            return torch.eye(3, dtype=points.dtype, device=points.device).expand(points.shape[0], 3, 3)
        rotations = object_rotations if self.config.object_frame == "object" else door_rotations
        return rotations(points).to(points.dtype)

    def _normalize(self, points: Tensor, rotation: Tensor) -> Tensor:
        """P' = R (P - c), c the cloud's centre by `cloud_center` (`geometry.normalize_cloud`)."""
        return normalize_cloud(points, rotation, self.config.cloud_center)

    def _evidence(self, points: Tensor, normalized: Tensor, rotation: Tensor) -> ContactEvidence:
        """The PointNet on `normalized` (at `inference_dtype`), with the clouds and frame it saw."""
        log_probs, _, votes = self._infer("segmentation", normalized)
        return ContactEvidence(points, normalized, rotation, log_probs[..., 1].float(), votes)

    def _contact_point(
        self,
        batch: dict[str, Tensor],
        normalized: Tensor,
        rotation: Tensor,
        track: bool = False,
        mode: str | None = None,
    ) -> Tensor:
        """p* of the batch by `mode` (default `contact_point_mode`); with `track`, the episode's tracked p*
        (`contact_tracking`), updated by it."""
        points = batch[OBS_POINT_CLOUD]
        if self.config.contact_source == "oracle":
            return contact_point_from_labels(points, contact_labels(batch))
        evidence = self._evidence(points, normalized, rotation)
        if not (track and self.config.contact_tracking):
            return self.contact_estimator.estimate(evidence, mode)
        self._contact_track = self.contact_estimator.track(self._contact_track, evidence, batch[OBS_STATE])
        return self._contact_track.point

    def forward(self, batch: dict[str, Tensor]) -> tuple[Tensor, dict]:
        """Training loss of algorithm 3.1: weighted pose MSE + beta KL in A_t, plus the segmentation loss.

        The frame uses the labelled contact point, so the CVAE loss sends no gradient into the PointNet, which
        learns from its own loss only (line 11 of algorithm 3.1); every parameter is used in every call
        (data-parallel training needs that).
        """
        points = batch[OBS_POINT_CLOUD]
        labels = contact_labels(batch)
        rotation = self.door_rotation(batch)
        normalized = self._normalize(points, rotation)
        if self.training:
            update_references(self.model, self.contact_estimator, points, normalized, rotation, labels)
        segmentation, segmentation_dict = self.segmentation_loss(points, labels, rotation, normalized)
        if self.config.use_object_frame:
            contact_point = contact_point_from_labels(points, labels)
        else:
            contact_point = points.new_zeros(points.shape[0], 3)
        state = pose_to_contact_frame(batch[OBS_STATE], rotation, contact_point)
        target = pose_to_contact_frame(batch[ACTION], rotation, contact_point)  # (B, k, 10)
        is_pad = batch.get("action_is_pad")
        if is_pad is None:
            is_pad = torch.zeros(target.shape[:2], dtype=torch.bool, device=target.device)
        actions_hat, (mu, log_sigma_x2) = self.model(
            state, self._encoder_cloud(points, normalized), target, is_pad
        )

        reconstruction, loss_dict = self._reconstruction_loss(actions_hat, target, is_pad)
        # KL(q(z | a, o) || N(0, I)), summed over latent dimensions, averaged over the batch (as in ACT).
        kld = (-0.5 * (1 + log_sigma_x2 - mu.pow(2) - log_sigma_x2.exp())).sum(-1).mean()
        loss = (
            reconstruction + self.config.kl_weight * kld + self.config.segmentation_loss_weight * segmentation
        )
        loss_dict |= {
            "reconstruction_loss": reconstruction.item(),
            "kld_loss": kld.item(),
        } | segmentation_dict
        return loss, loss_dict

    def segmentation_loss(
        self, points: Tensor, labels: Tensor, rotation: Tensor, normalized: Tensor | None = None
    ) -> tuple[Tensor, dict]:
        """The PointNet's own loss and its log (`pointnet_training.segmentation_loss`)."""
        return segmentation_loss(
            self.model.segmentation,
            self.contact_estimator,
            self.config,
            points,
            labels,
            rotation,
            normalized,
            self.training,
        )

    def _reconstruction_loss(
        self, actions_hat: Tensor, target: Tensor, is_pad: Tensor
    ) -> tuple[Tensor, dict]:
        """lambda_p MSE(p) + lambda_r MSE(rot6d) + lambda_w MSE(w) over the non-padded steps."""
        valid = (~is_pad).unsqueeze(-1).to(actions_hat.dtype)  # (B, k, 1)
        squared = (actions_hat - target).pow(2) * valid

        def masked_mean(part: slice) -> Tensor:
            return squared[..., part].sum() / (valid.sum() * (part.stop - part.start)).clamp_min(1)

        position, rotation, width = (
            masked_mean(slice(0, 3)),
            masked_mean(slice(3, 9)),
            masked_mean(slice(9, 10)),
        )
        loss = (
            self.config.lambda_position * position
            + self.config.lambda_rotation * rotation
            + self.config.lambda_width * width
        )
        return loss, {
            "position_mse": position.item(),
            "rotation_mse": rotation.item(),
            "width_mse": width.item(),
        }

    def _encoder_cloud(self, points: Tensor, normalized: Tensor) -> Tensor:
        """Cloud seen by the DP3 encoder: P' = R (P - c) (`cloud_center`), with `scale_invariant_cloud` scaled to
        the training doors' size (`ContactPointEstimator.size_factors`; as it is until a training batch has set
        that size); the raw base-frame cloud in the ablation, so that the base-frame policy still sees where the
        door is."""
        if not self.config.use_object_frame:
            return points
        if not self.config.scale_invariant_cloud or self.model.reference_door_height.isnan():
            return normalized
        return normalized * self.contact_estimator.size_factors(normalized)[:, None, None]


class ObjectCentricACT(nn.Module):
    """The networks of the policy: PointNet segmentation (f_psi), DP3 cloud encoder, and ACT's CVAE with
    encoder q_phi(z | a^A, o^A) over [CLS, state, actions] tokens and decoder pi_theta over [z, state, cloud]
    tokens (ACT's transformer encoder + a decoder with `chunk_size` learned queries).
    """

    def __init__(self, config: ObjectCentricACTConfig):
        super().__init__()
        self.config = config
        d = config.dim_model
        self.segmentation = PointNetSegmentation(
            widths=tuple(config.pointnet_widths),
            head_widths=tuple(config.pointnet_head_widths),
            input_transform=config.pointnet_input_transform,
            vote_head=config.contact_votes,
        )
        self.cloud_encoder = DP3Encoder(3, config.dp3_out_channels, tuple(config.dp3_hidden))
        # Height and width [m] of the training doors' clouds (`scale_invariant_cloud`); NaN until the first
        # training batch.
        reference = torch.tensor(float("nan")) if config.scale_invariant_cloud else None
        self.register_buffer("reference_door_height", reference)
        self.register_buffer("reference_door_width", None if reference is None else reference.clone())
        # Where the labelled p* lies in the training clouds' door frame, at that size (`contact_prior_radius`).
        place = torch.full((3,), float("nan")) if config.contact_prior_radius is not None else None
        self.register_buffer("reference_contact_point", place)
        # Half the extent [m] of the PointNet's confident points along each door axis in the training clouds
        # (`contact_extent_bound`).
        extent = torch.full((3,), float("nan")) if config.contact_extent_bound else None
        self.register_buffer("reference_contact_extent", extent)

        # CVAE encoder (training only), BERT-style: the CLS output gives [mu, 2 log sigma] of z.
        self.vae_encoder = ACTEncoder(config, is_vae_encoder=True)
        self.vae_encoder_cls_embed = nn.Embedding(1, d)
        self.vae_encoder_state_input_proj = nn.Linear(POSE_DIM, d)
        self.vae_encoder_action_input_proj = nn.Linear(POSE_DIM, d)
        self.vae_encoder_latent_output_proj = nn.Linear(d, 2 * config.latent_dim)
        self.register_buffer(
            "vae_encoder_pos_enc",
            create_sinusoidal_pos_embedding(2 + config.chunk_size, d).unsqueeze(1),  # (2 + k, 1, D)
            persistent=False,
        )

        # CVAE decoder (the policy): transformer over [z, state, cloud] tokens.
        self.encoder = ACTEncoder(config)
        self.decoder = ACTDecoder(config)
        self.encoder_latent_input_proj = nn.Linear(config.latent_dim, d)
        self.encoder_state_input_proj = nn.Linear(POSE_DIM, d)
        self.encoder_cloud_input_proj = nn.Linear(config.dp3_out_channels, d)
        self.encoder_pos_embed = nn.Embedding(3, d)
        self.decoder_pos_embed = nn.Embedding(config.chunk_size, d)
        self.action_head = nn.Linear(d, POSE_DIM)

        # As ACT: Xavier initialisation of the transformers.
        for p in chain(self.vae_encoder.parameters(), self.encoder.parameters(), self.decoder.parameters()):
            if p.dim() > 1:
                nn.init.xavier_uniform_(p)

    def encode_latent(self, state: Tensor, actions: Tensor, is_pad: Tensor) -> tuple[Tensor, Tensor]:
        """q_phi(z | a^A_{t:t+k}, o^A_t).

        Args:
            state: (B, 10) state in A_t.
            actions: (B, k, 10) target chunk in A_t.
            is_pad: (B, k) True where the chunk runs past the episode end (masked as keys).

        Returns:
            mu, log_sigma_x2: (B, latent_dim) each; log_sigma_x2 = 2 log sigma (ACT's parametrisation).
        """
        batch_size = state.shape[0]
        tokens = torch.cat(
            [
                self.vae_encoder_cls_embed.weight.expand(batch_size, 1, -1),  # (B, 1, D)
                self.vae_encoder_state_input_proj(state).unsqueeze(1),  # (B, 1, D)
                self.vae_encoder_action_input_proj(actions),  # (B, k, D)
            ],
            dim=1,
        )
        not_pad = torch.zeros((batch_size, 2), dtype=torch.bool, device=state.device)
        cls_out = self.vae_encoder(
            tokens.transpose(0, 1),
            pos_embed=self.vae_encoder_pos_enc,
            key_padding_mask=torch.cat([not_pad, is_pad], dim=1),
        )[0]  # (B, D)
        params = self.vae_encoder_latent_output_proj(cls_out)
        return params[:, : self.config.latent_dim], params[:, self.config.latent_dim :]

    def decode(self, state: Tensor, cloud: Tensor, latent: Tensor) -> Tensor:
        """pi_theta(a^A_{t:t+k} | o^A_t, z).

        Args:
            state: (B, 10) state in A_t.
            cloud: (B, N, 3) normalised cloud.
            latent: (B, latent_dim) style variable z.

        Returns:
            (B, chunk_size, 10) actions in A_t.
        """
        tokens = torch.stack(
            [
                self.encoder_latent_input_proj(latent),
                self.encoder_state_input_proj(state),
                self.encoder_cloud_input_proj(self.cloud_encoder(cloud)),
            ],
            dim=0,
        )  # (3, B, D)
        pos_embed = self.encoder_pos_embed.weight.unsqueeze(1)  # (3, 1, D)
        encoder_out = self.encoder(tokens, pos_embed=pos_embed)
        queries = torch.zeros(
            (self.config.chunk_size, state.shape[0], self.config.dim_model),
            dtype=tokens.dtype,
            device=tokens.device,
        )
        decoder_out = self.decoder(
            queries,
            encoder_out,
            encoder_pos_embed=pos_embed,
            decoder_pos_embed=self.decoder_pos_embed.weight.unsqueeze(1),
        )  # (k, B, D)
        return self.action_head(decoder_out.transpose(0, 1))

    def forward(
        self, state: Tensor, cloud: Tensor, actions: Tensor | None = None, is_pad: Tensor | None = None
    ) -> tuple[Tensor, tuple[Tensor, Tensor] | tuple[None, None]]:
        """Predict a chunk; with `actions` (training) z is sampled from q_phi, else z = 0 (inference).

        Returns:
            actions_hat: (B, chunk_size, 10) in A_t.
            (mu, log_sigma_x2): (B, latent_dim) each, or (None, None) without `actions`.
        """
        if actions is None:
            latent = state.new_zeros(state.shape[0], self.config.latent_dim)
            return self.decode(state, cloud, latent), (None, None)
        mu, log_sigma_x2 = self.encode_latent(state, actions, is_pad)
        latent = mu + log_sigma_x2.div(2).exp() * torch.randn_like(mu)  # reparameterisation trick
        return self.decode(state, cloud, latent), (mu, log_sigma_x2)
