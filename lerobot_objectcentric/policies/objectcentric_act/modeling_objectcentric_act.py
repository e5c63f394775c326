"""Object-centric ACT policy (paper sections 3.1-3.3, algorithms 3.1 and 3.2).

A PointNet segments the door cloud into contact / non-contact points; the contact point p* and the door
rotation R (world-to-door, fitted on the door cloud when a chunk is predicted) define the contact frame A_t.
State and action chunks are expressed in A_t, the cloud is normalised by R about its centre (`cloud_center`)
and encoded by a DP3 encoder, and an ACT-style CVAE predicts a chunk of k poses in A_t that goes back to the
base frame with the (R, p*) of the observation it was predicted from.

The frame transforms live here, not in processor steps: at inference p* comes from this policy's own PointNet,
and only the policy knows which queued action came from which chunk (the door turns while it opens, so the
current frame would be the wrong one for older actions).
"""

import json
import logging
import math
from collections import deque
from itertools import chain
from pathlib import Path
from typing import Any

import torch
import torch.nn.functional as F
from huggingface_hub.constants import CONFIG_NAME
from lerobot.policies.act.modeling_act import (
    ACTDecoder,
    ACTEncoder,
    ACTTemporalEnsembler,
    create_sinusoidal_pos_embedding,
)
from lerobot.policies.pretrained import PreTrainedPolicy
from lerobot.utils.constants import ACTION, OBS_STATE
from safetensors import safe_open
from torch import Tensor, nn
from torch.func import functional_call

from lerobot_objectcentric.constants import OBS_CONTACT_LABEL, OBS_POINT_CLOUD
from lerobot_objectcentric.contact_tracking import ContactTrack, confident_mean, track_contact_point
from lerobot_objectcentric.geometry import (
    MIN_DOOR_HEIGHT,
    clamp_to_centre_bounds,
    cloud_centers,
    cut_extents,
    door_extents,
    door_rotations,
    from_cloud_frame,
    height_factors,
    masked_extents,
    normalize_cloud,
    pose_from_contact_frame,
    pose_to_contact_frame,
    to_cloud_frame,
)
from lerobot_objectcentric.hub.model_card import ObjectCentricModelCardMixin
from lerobot_objectcentric.hub.safety import VerifiedHubLoadMixin
from lerobot_objectcentric.models.dp3_encoder import DP3Encoder
from lerobot_objectcentric.models.pointnet import PointNetSegmentation, feature_transform_regularizer
from lerobot_objectcentric.pointcloud import cut_clouds, occlude_spheres, thin_clouds
from lerobot_objectcentric.policies.objectcentric_act.configuration_objectcentric_act import (
    DOOR_AXES,
    POSE_DIM,
    ObjectCentricACTConfig,
)
from lerobot_objectcentric.precision import has_native_bfloat16

SEGMENTATION_PREFIX = "model.segmentation."
VOTE_WEIGHT = f"{SEGMENTATION_PREFIX}vote.weight"
REFERENCE_HEIGHT = "model.reference_door_height"
REFERENCE_WIDTH = "model.reference_door_width"
REFERENCE_CONTACT = "model.reference_contact_point"
REFERENCE_EXTENT = "model.reference_contact_extent"
# Weight of each training batch in the running means of the reference door size and contact point (as
# BatchNorm's momentum).
REFERENCE_MOMENTUM = 0.01
# Door sizes the contact prior tries, evenly spaced, when no candidate fits the size read
# (`contact_prior_max_door_scale`): 0.06 apart in factor over its default range, which moves a candidate
# on the door by at most 2.4 cm, under the prior's radius.
PRIOR_SIZE_STEPS = 9


class ObjectCentricACTPolicy(ObjectCentricModelCardMixin, VerifiedHubLoadMixin, PreTrainedPolicy):
    """Object-centric imitation policy for articulated-object manipulation (door opening)."""

    config_class = ObjectCentricACTConfig
    name = "objectcentric_act"

    def __init__(self, config: ObjectCentricACTConfig, **kwargs):
        """
        Args:
            config: Policy configuration; its features must pass `validate_features()`.
            **kwargs: Ignored (LeRobot's factory passes `dataset_stats` and `dataset_meta`; the normaliser lives
                in the processors).
        """
        super().__init__(config)
        config.validate_features()
        self.config = config
        self.model = ObjectCentricACT(config)
        self._bfloat16_cache: tuple[tuple, dict[str, Tensor]] | None = None  # see `_bfloat16_weights`
        self._bfloat16_checked = False  # see `_warn_if_bfloat16_is_emulated`
        if config.temporal_ensemble_coeff is not None:
            self.temporal_ensembler = ACTTemporalEnsembler(config.temporal_ensemble_coeff, config.chunk_size)
        self.reset()

    @classmethod
    def _load_as_safetensor(
        cls, model: "ObjectCentricACTPolicy", model_file: str, map_location: str, strict: bool
    ):
        """Load the weights; a checkpoint saved before the vote head existed (no `contact_votes` in its
        config, so the new default, True, applies) has no vote weights and loads as what it was trained as,
        the paper's PointNet, instead of with a randomly initialised vote head. Likewise one saved before
        `scale_invariant_cloud` has no reference door height and loads with its encoder cloud in metres, one
        saved before the reference door width sizes its doors by their height alone, one saved before
        `contact_prior_radius` has no reference contact point and loads without the prior, one saved before
        `contact_extent_bound` loads without the bound, and one whose saved config (beside the weights, locally
        and in the Hub cache) has no `cloud_center` was trained on clouds centred on their centroid and loads
        with that."""
        with safe_open(model_file, framework="pt") as weights:
            keys = set(weights.keys())  # safe_open has no `in`
        saved_config = Path(model_file).with_name(CONFIG_NAME)
        if (
            model.config.cloud_center != "centroid"
            and saved_config.is_file()
            and "cloud_center" not in json.loads(saved_config.read_text())
        ):
            logging.info("The checkpoint's config has no cloud_center (saved before it existed): centroid.")
            model.config.cloud_center = "centroid"
        if model.config.contact_votes and VOTE_WEIGHT not in keys:
            logging.info(
                "The checkpoint has no PointNet vote head (saved before it existed): contact_votes=False."
            )
            model.config.contact_votes = False
            model.model.segmentation.vote = None
        if model.config.scale_invariant_cloud and REFERENCE_HEIGHT not in keys:
            logging.info(
                "The checkpoint has no reference door height (saved before it existed): "
                "scale_invariant_cloud=False."
            )
            model.config.scale_invariant_cloud = False
            model.model.reference_door_height = model.model.reference_door_width = None
        if model.model.reference_door_width is not None and REFERENCE_WIDTH not in keys:
            logging.info(
                "The checkpoint has no reference door width (saved before it existed): doors sized by their height."
            )
            model.model.reference_door_width = None
        if model.config.contact_prior_radius is not None and REFERENCE_CONTACT not in keys:
            logging.info(
                "The checkpoint has no reference contact point (saved before it existed): contact_prior_radius=None."
            )
            model.config.contact_prior_radius = None
            model.model.reference_contact_point = None
        if model.config.contact_extent_bound and REFERENCE_EXTENT not in keys:
            logging.info(
                "The checkpoint has no reference contact extent (saved before it existed): "
                "contact_extent_bound=False."
            )
            model.config.contact_extent_bound = False
            model.model.reference_contact_extent = None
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
    def predict_contact_point(self, batch: dict[str, Tensor], mode: str | None = None) -> Tensor:
        """Contact point p* (B, 3) in the base frame of this observation alone: from labels with
        `contact_source="oracle"`, else from the PointNet's scores by `mode` (default `contact_point_mode`;
        algorithm 3.2, line 6), held by `contact_extent_bound`. Chunks use the tracked p* (`contact_tracking`),
        which also depends on earlier steps."""
        self._eval_mode()
        rotation = self.door_rotation(batch)
        normalized = self._normalize(batch[OBS_POINT_CLOUD], rotation)
        return self._contact_point(batch, normalized, rotation, mode=mode)

    @property
    def tracked_contact_point(self) -> Tensor | None:
        """The tracked p* (B, 3) the last chunk used (`contact_tracking`), or None before the first chunk of
        an episode and without tracking."""
        return None if self._contact_track is None else self._contact_track.point

    @torch.no_grad()
    def contact_scores(self, batch: dict[str, Tensor]) -> Tensor:
        """Per-point contact log-probabilities (B, N) of the PointNet on the door-normalised cloud (before the
        contact prior, which `contact_candidates` applies)."""
        self._eval_mode()
        normalized = self._normalize(batch[OBS_POINT_CLOUD], self.door_rotation(batch))
        return self._infer("segmentation", normalized)[0][..., 1].float()

    @torch.no_grad()
    def contact_candidates(self, batch: dict[str, Tensor]) -> tuple[Tensor, Tensor]:
        """The scores (B, N) and base-frame points (B, N, 3) that `contact_point_from_scores` takes p* from at
        inference (`_candidates`): the PointNet's, with the points moved to their votes (`contact_votes`) and
        those far from the training p* left out (`contact_prior_radius`); `contact_extent_bound` then moves
        that p* (`predict_contact_point` gives the result)."""
        self._eval_mode()
        points = batch[OBS_POINT_CLOUD]
        rotation = self.door_rotation(batch)
        return self._segment(points, self._normalize(points, rotation), rotation)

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
        return door_rotations(points).to(points.dtype)

    def _normalize(self, points: Tensor, rotation: Tensor) -> Tensor:
        """P' = R (P - c), c the cloud's centre by `cloud_center` (`geometry.normalize_cloud`)."""
        return normalize_cloud(points, rotation, self.config.cloud_center)

    def _infer(self, name: str, *args: Tensor) -> Any:
        """Call the network `self.model.<name>` (`""` = the CVAE) at `inference_dtype`.

        bfloat16 runs it under autocast with bfloat16 copies of the weight matrices made once
        (`_bfloat16_weights`): autocast alone casts every weight again at every call, which cost a large
        part of what bfloat16 saves on the paper preset.
        """
        module = self.model.get_submodule(name)
        if self.config.inference_dtype == "float32":
            return module(*args)
        self._warn_if_bfloat16_is_emulated(args[0].device)
        prefix = f"{name}." if name else ""
        weights = {
            k.removeprefix(prefix): w for k, w in self._bfloat16_weights().items() if k.startswith(prefix)
        }
        with torch.autocast(args[0].device.type, dtype=torch.bfloat16):
            return functional_call(module, weights, args)

    def _warn_if_bfloat16_is_emulated(self, device: torch.device) -> None:
        """bfloat16 is a speed option, and without bfloat16 matrix units it is the slowest one: on an AVX2
        CPU (no AMX, no AVX-512 BF16) a 512 x 2048 matrix product ran at 0.2 G multiply-adds/s against 27 in
        float32. Warn once, naming the fix, rather than switch precision behind the user's back."""
        if self._bfloat16_checked:
            return
        self._bfloat16_checked = True
        if not has_native_bfloat16(device):
            logging.warning(
                "inference_dtype='bfloat16' on %s, which has no native bfloat16 matrix multiply: it is "
                "emulated and far slower than float32 here. Use --policy.inference_dtype=float32.",
                device,
            )

    def _bfloat16_weights(self) -> dict[str, Tensor]:
        """`self.model`'s parameters with the matrices in bfloat16, cast again when a parameter changed (an
        optimiser step or `load_state_dict` moves its version counter, `.to()` its storage)."""
        params = dict(self.model.named_parameters())
        key = tuple((p._version, p.data_ptr()) for p in params.values())
        if self._bfloat16_cache is None or self._bfloat16_cache[0] != key:
            weights = {k: p.detach().to(torch.bfloat16) if p.ndim > 1 else p for k, p in params.items()}
            self._bfloat16_cache = (key, weights)
        return self._bfloat16_cache[1]

    def _segment(self, points: Tensor, normalized: Tensor, rotation: Tensor) -> tuple[Tensor, Tensor]:
        """The PointNet on `normalized`, then `_candidates`: the scores (B, N) and base-frame points (B, N, 3)
        p* is estimated from."""
        log_probs, _, votes = self._infer("segmentation", normalized)
        return self._candidates(points, normalized, rotation, log_probs[..., 1].float(), votes)

    def _candidates(
        self, points: Tensor, normalized: Tensor, rotation: Tensor, scores: Tensor, votes: Tensor | None
    ) -> tuple[Tensor, Tensor]:
        """The scores (B, N) and base-frame points (B, N, 3) p* is taken from: the points moved to their votes
        (`contact_votes`), those on the panel left out (`contact_min_standoff`), and those far from the training
        p* (`contact_prior_radius`, at the door size read or, with none near, at any size down to
        `contact_prior_max_door_scale`'s)."""
        voted = self._voted_points(points, normalized, votes, rotation)
        standing = self._out_of_panel(normalized)
        scores = scores.masked_fill(~standing, -torch.inf)
        prior = self.model.reference_contact_point
        if self.config.contact_prior_radius is None or prior.isnan().any():
            return scores, voted
        factors = self._size_factors(normalized)
        aligned = to_cloud_frame(voted, points, normalized, rotation)  # each candidate from its own point
        inside = standing & self._near_prior(aligned, normalized, factors)
        none = ~inside.any(dim=1, keepdim=True)
        if self.config.contact_prior_max_door_scale is not None and none.any() and self._sized_by_width():
            # With no candidate near the place, the door may be cut along both axes, and then its size is only
            # bounded: from the largest door allowed for up to the size read (a cut only shortens an extent).
            low = factors.clamp_max(1.0 / self.config.contact_prior_max_door_scale)  # the largest door's
            for share in torch.linspace(0.0, 1.0, PRIOR_SIZE_STEPS).tolist():
                near = self._near_prior(aligned, normalized, low.lerp(factors, share))
                inside = inside | (none & standing & near)
            none = ~inside.any(dim=1, keepdim=True)
        place = from_cloud_frame(prior / factors[:, None, None], points[:, :1], normalized[:, :1], rotation)
        return (
            scores.masked_fill(~(inside | none), -torch.inf),
            torch.where(none.unsqueeze(-1), place.expand_as(voted), voted),
        )

    def _size_factors(self, normalized: Tensor) -> Tensor:
        """Factors (B,) from these door clouds to the training doors' size (`scale_invariant_cloud`,
        `geometry.height_factors`); 1 without it, and before a training batch has set that size."""
        reference = self.model.reference_door_height if self.config.scale_invariant_cloud else None
        if reference is None or reference.isnan():
            return normalized.new_ones(normalized.shape[0])
        return height_factors(normalized, reference, self.model.reference_door_width)

    def _out_of_panel(self, normalized: Tensor) -> Tensor:
        """Which points of the door clouds (B, N) may be the handle: those standing `contact_min_standoff` or
        more out of the panel's plane, the median of the clouds along the door's normal (most points lie on
        the panel); every point of a cloud with none (the handle hidden), and without `contact_min_standoff`."""
        if self.config.contact_min_standoff is None:
            return torch.ones_like(normalized[..., 0], dtype=torch.bool)
        depth = normalized[..., 0]
        standoff = (depth - depth.median(dim=1, keepdim=True).values).abs()
        standing = standoff >= self.config.contact_min_standoff
        return standing | ~standing.any(dim=1, keepdim=True)

    def _near_prior(self, aligned: Tensor, normalized: Tensor, factors: Tensor) -> Tensor:
        """Which candidates (`aligned` (B, N, 3), in the door frame of `normalized`) lie within
        `contact_prior_radius` of the prior's place (B, N), the clouds read at `factors` (B,) of their size."""
        # A door cut by the image's edge moves its box centre, and the prior's place with it, by up to
        # `cut_extents` along each axis; a candidate that far off the place along it still counts.
        cut = self._cut_extents(normalized, factors)[:, None]
        offset = (aligned * factors[:, None, None] - self.model.reference_contact_point).abs() - cut
        return offset.clamp_min(0.0).norm(dim=-1) <= self.config.contact_prior_radius

    def _sized_by_width(self) -> bool:
        """Whether door clouds are sized against both the training doors' height and width (a checkpoint
        saved before the reference width has only the height; see `scale_invariant_cloud`)."""
        height, width = self.model.reference_door_height, self.model.reference_door_width
        return self.config.scale_invariant_cloud and width is not None and not height.isnan()

    def _cut_extents(self, normalized: Tensor, factors: Tensor) -> Tensor:
        """Half of what the scaled door clouds lack of the training doors' width and height (B, 3)
        (`geometry.cut_extents`); 0 without a reference size."""
        if not self._sized_by_width():
            return normalized.new_zeros(normalized.shape[0], 3)
        return cut_extents(
            normalized, factors, self.model.reference_door_height, self.model.reference_door_width
        )

    def _voted_points(
        self, points: Tensor, normalized: Tensor, votes: Tensor | None, rotation: Tensor
    ) -> Tensor:
        """`points` (base frame) moved to their votes along `vote_axes`; `points` itself without votes."""
        if votes is None:
            return points
        # Votes and points share the normalised (door-aligned) frame, so their difference is the offset along
        # the door axes; kept along `vote_axes` only, then rotated back to the base frame (p = p' R).
        offset = votes.float() - normalized
        mask = offset.new_tensor([axis in self.config.vote_axes for axis in DOOR_AXES])
        return points + (offset * mask) @ rotation

    def _bound_to_handle(
        self, estimate: Tensor, points: Tensor, normalized: Tensor, scores: Tensor, rotation: Tensor
    ) -> Tensor:
        """`estimate` (B, 3) moved, along `vote_axes`, to where the middle of a handle as long as the training
        clouds' can lie, given where this cloud's confident points (`scores` (B, N); base-frame `points`, their
        `normalized` door-frame copy) end (`contact_extent_bound`); unchanged without confident points or a
        reference extent."""
        half = self.model.reference_contact_extent
        if half is None or half.isnan().any():
            return estimate
        confident = scores.exp() >= self.config.contact_confidence
        low, high = masked_extents(normalized, confident)
        anchor, anchor_normalized = points[:, :1], normalized[:, :1]
        aligned = to_cloud_frame(estimate.unsqueeze(1), anchor, anchor_normalized, rotation).squeeze(1)
        axes = aligned.new_tensor([axis in self.config.vote_axes for axis in DOOR_AXES], dtype=torch.bool)
        bound = axes & confident.any(dim=1, keepdim=True)
        aligned = torch.where(bound, clamp_to_centre_bounds(aligned, low, high, half), aligned)
        return from_cloud_frame(aligned.unsqueeze(1), anchor, anchor_normalized, rotation).squeeze(1)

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
            return contact_point_from_labels(points, _contact_labels(batch))
        scores, candidates = self._segment(points, normalized, rotation)
        mode, topk = mode or self.config.contact_point_mode, self.config.contact_topk
        if not (track and self.config.contact_tracking):
            estimate = contact_point_from_scores(candidates, scores, mode, topk)
            return self._bound_to_handle(estimate, points, normalized, scores, rotation)
        confident = (scores.exp() >= self.config.contact_confidence).sum(dim=1)
        if mode == "topk_mean":
            # Relative to the most probable point: the same weighted mean, which cannot underflow to zero.
            relative = (scores - scores.amax(dim=1, keepdim=True)).exp()
            candidate = confident_mean(candidates, relative, confident, topk)
        else:
            candidate = contact_point_from_scores(candidates, scores, mode, topk)
        candidate = self._bound_to_handle(candidate, points, normalized, scores, rotation)
        self._contact_track = track_contact_point(
            self._contact_track,
            candidate,
            confident,
            batch[OBS_STATE],
            self.config.tracking_grasp_width,
            self.config.tracking_attach_radius,
            self.config.tracking_empty_width,
        )
        return self._contact_track.point

    def forward(self, batch: dict[str, Tensor]) -> tuple[Tensor, dict]:
        """Training loss of algorithm 3.1: weighted pose MSE + beta KL in A_t, plus the segmentation loss.

        The frame uses the labelled contact point, so the CVAE loss sends no gradient into the PointNet, which
        learns from its own loss only (line 11 of algorithm 3.1); every parameter is used in every call
        (data-parallel training needs that).
        """
        points = batch[OBS_POINT_CLOUD]
        labels = _contact_labels(batch)
        rotation = self.door_rotation(batch)
        normalized = self._normalize(points, rotation)
        if self.training:
            self._update_references(points, normalized, rotation, labels)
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
        """The PointNet's own loss (algorithm 3.1, line 11): class-weighted NLL + the feature-transform
        regulariser, plus the vote error with `contact_votes`; on the occluded cloud with
        `occlusion_probability` (in training mode).

        Args:
            points: (B, N, 3) door clouds, base frame [m]. labels: (B, N) contact labels.
            rotation: (B, 3, 3) their door rotations. normalized: `self._normalize(points, rotation)`, if known.
        """
        labelled_point = contact_point_from_labels(points, labels)
        seen, seen_labels, whole = self._augment(points, labels, labelled_point, rotation)
        if seen is not points or normalized is None:
            normalized = self._normalize(seen, rotation)
        log_probs, feature_transform, votes = self.model.segmentation(normalized)
        nll = self._segmentation_nll(log_probs, seen_labels)
        regularizer = feature_transform_regularizer(feature_transform)
        loss = nll + self.config.feature_transform_reg_weight * regularizer
        with torch.no_grad():  # p* by the inference rule on this observation alone (no tracking)
            scores, candidates = self._candidates(seen, normalized, rotation, log_probs[..., 1], votes)
            if self.training and self.model.reference_contact_extent is not None:
                self._update_contact_extent(normalized[whole], scores[whole])
            predicted = contact_point_from_scores(
                candidates, scores, self.config.contact_point_mode, self.config.contact_topk
            )
            predicted = self._bound_to_handle(predicted, seen, normalized, scores, rotation)
            contact_error = (predicted - labelled_point).norm(dim=-1).mean()
        loss_dict = {
            "segmentation_nll": nll.item(),
            "feature_transform_reg": regularizer.item(),
            "contact_error_m": contact_error.item(),
        }
        if votes is not None:
            # p* in the frame of the votes: normalize_cloud's P' = (P - c) R^T.
            center = cloud_centers(seen, rotation, self.config.cloud_center)
            target = (labelled_point - center).unsqueeze(1) @ rotation.transpose(-1, -2)
            vote_error = self._vote_error(votes, normalized, target.squeeze(1))
            loss = loss + self.config.vote_loss_weight * vote_error
            loss_dict["vote_error_m"] = vote_error.item()
        return loss, loss_dict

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

    def _augment(
        self, points: Tensor, labels: Tensor, contact_point: Tensor, rotation: Tensor
    ) -> tuple[Tensor, Tensor, Tensor]:
        """The door cloud and labels the PointNet trains on (in training mode): with `door_cut_probability`, cut
        across the door's width and height (`_cut_door`); with `occlusion_probability`, a sphere near p* hidden
        (`occlude_spheres`); then with `sparse_cloud_probability`, thinned (`thin_clouds`). Also (B,) True for
        the clouds left as they were."""
        config = self.config
        batch_size, num_points = points.shape[:2]
        device = points.device
        whole = torch.ones(batch_size, dtype=torch.bool, device=device)
        if not self.training:
            return points, labels, whole
        if config.door_cut_probability > 0.0:
            applied = torch.rand(batch_size, device=device) < config.door_cut_probability
            points, labels = self._cut_door(points, labels, contact_point, rotation, applied)
            whole &= ~applied
        if config.occlusion_probability > 0.0:
            spread = config.occlusion_spread * (2 * torch.rand(batch_size, 3, device=device) - 1)
            low, high = config.occlusion_radius
            radii = low + (high - low) * torch.rand(batch_size, device=device)
            applied = torch.rand(batch_size, device=device) < config.occlusion_probability
            points, labels = occlude_spheres(points, labels, contact_point + spread, radii * applied)
            whole &= ~applied
        if config.sparse_cloud_probability > 0.0:
            fewest = max(1, math.ceil(config.sparse_cloud_min_fraction * num_points))
            keep = torch.randint(fewest, num_points + 1, (batch_size,), device=device)
            applied = torch.rand(batch_size, device=device) < config.sparse_cloud_probability
            points, labels = thin_clouds(points, labels, torch.where(applied, keep, num_points))
            whole &= ~applied | (keep == num_points)
        return points, labels, whole

    def _cut_door(
        self, points: Tensor, labels: Tensor, contact_point: Tensor, rotation: Tensor, applied: Tensor
    ) -> tuple[Tensor, Tensor]:
        """The door clouds (B, N, 3) where `applied` (B,) cut by one plane across the door's width and one across
        its height, each from a random end and by a random share of the cloud's extent up to
        `door_cut_max_fraction`, but no nearer to the labelled `contact_point` (B, 3) than `vote_radius`."""
        batch_size, device = points.shape[0], points.device
        sides = torch.where(torch.rand(batch_size, 2, device=device) < 0.5, -1.0, 1.0)
        # (B, 2, 3): the door's y (width) and z (height) axes, each pointing to the end it cuts from.
        normals = rotation[:, 1:] * sides[..., None]
        depth = points @ normals.mT  # (B, N, 2)
        end, start = depth.amax(dim=1), depth.amin(dim=1)
        share = self.config.door_cut_max_fraction * torch.rand(batch_size, 2, device=device)
        handle = (contact_point.unsqueeze(1) @ normals.mT).squeeze(1) + self.config.vote_radius
        offsets = torch.maximum(end - share * (end - start), handle)
        return cut_clouds(points, labels, normals, torch.where(applied[:, None], offsets, torch.inf))

    def _vote_error(self, votes: Tensor, points: Tensor, contact_point: Tensor) -> Tensor:
        """Mean distance [m] between p* and the votes of the points within `vote_radius` of it (any one frame:
        distances do not depend on it)."""
        near = ((points - contact_point[:, None]).norm(dim=-1) < self.config.vote_radius).to(votes.dtype)
        error = (votes - contact_point[:, None]).norm(dim=-1)
        return (error * near).sum() / near.sum().clamp_min(1)

    def _segmentation_nll(self, log_probs: Tensor, labels: Tensor) -> Tensor:
        """Class-weighted NLL of the per-point contact labels (see `contact_class_weight`)."""
        target = (labels > 0.5).long().reshape(-1)
        if self.config.contact_class_weight is None:
            # Inverse class frequency of this batch: with `nll_loss`'s weighted mean, each class counts half.
            counts = torch.bincount(target, minlength=2).to(log_probs.dtype).clamp_min(1)
            weight = counts.sum() / (2 * counts)
        else:
            weight = log_probs.new_tensor([1.0, self.config.contact_class_weight])
        return F.nll_loss(log_probs.reshape(-1, 2), target, weight=weight)

    def _encoder_cloud(self, points: Tensor, normalized: Tensor) -> Tensor:
        """Cloud seen by the DP3 encoder: P' = R (P - c) (`cloud_center`), with `scale_invariant_cloud` scaled to
        the training doors' size (`_size_factors`; as it is until a training batch has set that size); the raw
        base-frame cloud in the ablation, so that the base-frame policy still sees where the door is."""
        if not self.config.use_object_frame:
            return points
        if not self.config.scale_invariant_cloud or self.model.reference_door_height.isnan():
            return normalized
        return normalized * self._size_factors(normalized)[:, None, None]

    @torch.no_grad()
    def _update_references(
        self, points: Tensor, normalized: Tensor, rotation: Tensor, labels: Tensor
    ) -> None:
        """Running means over the training clouds that show a door (`REFERENCE_MOMENTUM` per batch; the first
        batch's mean to start): their door height and width (`scale_invariant_cloud`), then where their
        labelled p* lies in the door frame at that size (`contact_prior_radius`)."""
        extents = door_extents(normalized.float())
        door = extents[:, 2] > MIN_DOOR_HEIGHT
        if not door.any():
            return
        if self.config.scale_invariant_cloud:
            _update_running_mean(self.model.reference_door_height, extents[door, 2].mean())
            if self.model.reference_door_width is not None:
                _update_running_mean(self.model.reference_door_width, extents[door, 1].mean())
        if self.config.contact_prior_radius is not None:
            labelled = contact_point_from_labels(points, labels).unsqueeze(1)
            aligned = to_cloud_frame(labelled, points[:, :1], normalized[:, :1], rotation)[:, 0]
            place = aligned * self._size_factors(normalized)[:, None]
            _update_running_mean(self.model.reference_contact_point, place[door].float().mean(dim=0))

    def _update_contact_extent(self, normalized: Tensor, scores: Tensor) -> None:
        """Running mean of half the extent [m] of the confident points along each door axis, over the training
        clouds (whole, as a camera saw them; door-normalised) whose confident points are apart along every axis
        (`contact_extent_bound`)."""
        confident = scores.exp() >= self.config.contact_confidence
        low, high = masked_extents(normalized, confident)
        half = (high - low) / 2
        seen = (half > 0).all(dim=1)  # confident points apart along every axis (none: -inf)
        if seen.any():
            _update_running_mean(self.model.reference_contact_extent, half[seen].float().mean(dim=0))


def _update_running_mean(reference: Tensor, mean: Tensor) -> None:
    """`reference` moved `REFERENCE_MOMENTUM` of the way to `mean` in place; `mean` itself while it is NaN."""
    reference.copy_(torch.where(reference.isnan(), mean, reference.lerp(mean, REFERENCE_MOMENTUM)))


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


def contact_point_from_labels(points: Tensor, labels: Tensor) -> Tensor:
    """Ground-truth contact point p*: the mean of the labelled points (section 3.1).

    Args:
        points: (B, N, 3) cloud [m].
        labels: (B, N) contact labels (1 = contact); the dataset never has an all-zero row.

    Returns:
        (B, 3) contact points [m].
    """
    weights = labels.to(points.dtype)
    return (weights.unsqueeze(-1) * points).sum(dim=1) / weights.sum(dim=1, keepdim=True).clamp_min(1e-6)


def contact_point_from_scores(points: Tensor, contact_scores: Tensor, mode: str, topk: int) -> Tensor:
    """Predicted contact point p* from per-point contact scores (algorithm 3.2, line 6).

    Args:
        points: (B, N, 3) cloud [m].
        contact_scores: (B, N) contact log-probabilities.
        mode: "argmax" (the most confident point, the paper's rule) or "topk_mean" (contact-probability
            weighted mean of the `topk` most confident points).
        topk: Points averaged in "topk_mean".

    Returns:
        (B, 3) contact points [m].
    """
    batch_index = torch.arange(points.shape[0], device=points.device)
    if mode == "argmax":
        return points[batch_index, contact_scores.argmax(dim=1)]
    if mode != "topk_mean":
        raise ValueError(f"Unknown contact point mode {mode!r}; use 'argmax' or 'topk_mean'.")
    scores, index = contact_scores.topk(topk, dim=1)  # (B, k), most confident first
    weights = (scores - scores[:, :1]).exp()  # relative to the most confident: cannot underflow to zero
    selected = points[batch_index[:, None], index]  # (B, k, 3)
    return (weights.unsqueeze(-1) * selected).sum(dim=1) / weights.sum(dim=1, keepdim=True).clamp_min(1e-12)


def _contact_labels(batch: dict[str, Tensor]) -> Tensor:
    if OBS_CONTACT_LABEL not in batch:
        raise ValueError(
            f"'{OBS_CONTACT_LABEL}' is missing from the batch: training needs the per-point contact labels, and "
            "so does inference with contact_source='oracle' (record the env with obs_contact_label=True)."
        )
    labels, points = batch[OBS_CONTACT_LABEL], batch[OBS_POINT_CLOUD]
    if labels.ndim == 1:  # an unbatched observation: LeRobot's batch step only batches state and images
        labels = labels.unsqueeze(0)
    if labels.shape != points.shape[:2]:
        raise ValueError(
            f"'{OBS_CONTACT_LABEL}' must have one label per point of '{OBS_POINT_CLOUD}', i.e. shape "
            f"{tuple(points.shape[:2])}, got {tuple(labels.shape)} (resampling the cloud would misalign them)."
        )
    return labels
