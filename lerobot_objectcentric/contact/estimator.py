"""The contact-point estimator: p* from the PointNet's scores and votes on a door cloud.

One object, `ContactPointEstimator`, holds every rule between the PointNet's output and the p* the policy acts
on (votes, panel standoff, the prior of where p* lay in training, the mode, the extent bound, the tracker), so
that the policy, the contact-error benchmark and the visualiser take p* the same way. What it learns in
training (where p* lies in the door frame, how long the handle's confident part is) are running means kept as
buffers of the policy's model, which it reads and updates but does not own: they are saved with the weights.
"""

from dataclasses import dataclass
from typing import Protocol

import torch
from torch import Tensor

from lerobot_objectcentric.contact import rules
from lerobot_objectcentric.contact.config import ContactPointConfig
from lerobot_objectcentric.contact.gripper import resolve_band
from lerobot_objectcentric.contact.tracking import ContactTrack, confident_mean, track_contact_point
from lerobot_objectcentric.geometry import masked_extents, to_cloud_frame

# Weight of each training batch in the running means of the references (as BatchNorm's momentum).
REFERENCE_MOMENTUM = 0.01
# Door sizes the contact prior tries, evenly spaced, when no candidate fits the size read
# (`contact_prior_max_door_scale`): 0.06 apart in factor over its default range, which moves a candidate
# on the door by at most 2.4 cm, under the prior's radius.
PRIOR_SIZE_STEPS = 9


class References(Protocol):
    """Running means over the training clouds, in the door frame at the training doors' size (the policy's
    model keeps them as buffers). None where the feature is off or the checkpoint predates it; NaN before the
    first training batch."""

    reference_door_height: Tensor | None  # () [m]; None without `scale_invariant_cloud`
    reference_door_width: Tensor | None  # () [m]
    reference_contact_point: Tensor | None  # (3,) [m], where the labelled p* lies (`contact_prior_radius`)
    reference_contact_extent: (
        Tensor | None
    )  # (3,) [m], half the confident points' extent (`contact_extent_bound`)


@dataclass(frozen=True)
class ContactEvidence:
    """What p* is estimated from: a batch of door clouds, their door frame, and the PointNet's output on them.

    Attributes:
        points: (B, N, 3) the clouds in the base frame [m].
        normalized: (B, N, 3) the clouds in the door frame about their centre (`geometry.normalize_cloud`).
        rotation: (B, 3, 3) the world-to-door rotation R.
        scores: (B, N) contact log-probabilities.
        votes: (B, N, 3) each point's vote for p*, in the frame of `normalized`; None without a vote head.
    """

    points: Tensor
    normalized: Tensor
    rotation: Tensor
    scores: Tensor
    votes: Tensor | None = None


class ContactPointEstimator:
    """p* (B, 3), base frame, from `ContactEvidence`, by the rules `ContactPointConfig` sets.

    Args:
        config: The settings: a `ContactPointConfig`, or any config with its fields. The policy passes its own
            configuration, so a setting changed there (or by loading an old checkpoint) applies here too.
        references: The running means the prior, the size reading and the extent bound use (`References`).
    """

    def __init__(self, config: ContactPointConfig, references: References):
        self.config = config
        self.references = references

    def size_factors(self, normalized: Tensor) -> Tensor:
        """Factors (B,) from these door clouds to the training doors' size (`rules.size_factors`)."""
        refs = self.references
        return rules.size_factors(normalized, refs.reference_door_height, refs.reference_door_width)

    def voted_points(self, evidence: ContactEvidence) -> Tensor:
        """The base-frame points (B, N, 3) moved to their votes along `vote_axes` (the points without votes)."""
        return rules.voted_points(
            evidence.points, evidence.normalized, evidence.votes, evidence.rotation, self.config.vote_axes
        )

    def out_of_panel(self, normalized: Tensor) -> Tensor:
        """Which points (B, N) stand `contact_min_standoff` out of the panel (`rules.out_of_panel`)."""
        return rules.out_of_panel(normalized, self.config.contact_min_standoff)

    def near_prior(self, aligned: Tensor, normalized: Tensor, factors: Tensor) -> Tensor:
        """Which candidates (`aligned` (B, N, 3), door frame) lie within `contact_prior_radius` of the prior's
        place (B, N), the clouds read at `factors` (B,) of their size (`rules.near_place`)."""
        refs = self.references
        return rules.near_place(
            aligned,
            normalized,
            factors,
            refs.reference_contact_point,
            self.config.contact_prior_radius,
            refs.reference_door_height,
            refs.reference_door_width,
        )

    def candidates(self, evidence: ContactEvidence) -> tuple[Tensor, Tensor]:
        """The scores (B, N) and base-frame points (B, N, 3) p* is taken from: the points moved to their votes,
        those on the panel left out (`contact_min_standoff`, at -inf), and those far from the training p*
        (`contact_prior_radius`, at the door size read or, with none near, at any size down to
        `contact_prior_max_door_scale`'s); with no candidate near it, every point is the prior's place."""
        points, normalized, rotation = evidence.points, evidence.normalized, evidence.rotation
        voted = self.voted_points(evidence)
        standing = self.out_of_panel(normalized)
        scores = evidence.scores.masked_fill(~standing, -torch.inf)
        prior = self.references.reference_contact_point
        if self.config.contact_prior_radius is None or prior.isnan().any():
            return scores, voted
        factors = self.size_factors(normalized)
        aligned = to_cloud_frame(voted, points, normalized, rotation)  # each candidate from its own point
        inside = standing & self.near_prior(aligned, normalized, factors)
        none = ~inside.any(dim=1, keepdim=True)
        refs = self.references
        if (
            self.config.contact_prior_max_door_scale is not None
            and none.any()
            and rules.sized_by_width(refs.reference_door_height, refs.reference_door_width)
        ):
            # With no candidate near the place, the door may be cut along both axes, and then its size is only
            # bounded: from the largest door allowed for up to the size read (a cut only shortens an extent).
            low = factors.clamp_max(1.0 / self.config.contact_prior_max_door_scale)  # the largest door's
            for share in torch.linspace(0.0, 1.0, PRIOR_SIZE_STEPS).tolist():
                near = self.near_prior(aligned, normalized, low.lerp(factors, share))
                inside = inside | (none & standing & near)
            none = ~inside.any(dim=1, keepdim=True)
        place = rules.place_in_cloud(prior, factors, points, normalized, rotation)
        return (
            scores.masked_fill(~(inside | none), -torch.inf),
            torch.where(none.unsqueeze(-1), place.expand_as(voted), voted),
        )

    def bound(self, estimate: Tensor, evidence: ContactEvidence, scores: Tensor) -> Tensor:
        """`estimate` (B, 3) held along `vote_axes` where the middle of the handle can lie given the confident
        points of `scores` (B, N) (`contact_extent_bound`); unchanged without a reference extent."""
        half = self.references.reference_contact_extent
        if half is None or half.isnan().any():
            return estimate
        confident = scores.exp() >= self.config.contact_confidence
        return rules.bound_to_handle(
            estimate,
            evidence.points,
            evidence.normalized,
            evidence.rotation,
            confident,
            half,
            self.config.vote_axes,
        )

    def choose(
        self, evidence: ContactEvidence, candidates: tuple[Tensor, Tensor], mode: str | None = None
    ) -> Tensor:
        """p* (B, 3) from `candidates` (`self.candidates(evidence)`) by `mode` (default `contact_point_mode`),
        then held by the extent bound."""
        scores, points = candidates
        mode = mode or self.config.contact_point_mode
        estimate = rules.contact_point_from_scores(points, scores, mode, self.config.contact_topk)
        return self.bound(estimate, evidence, scores)

    def estimate(self, evidence: ContactEvidence, mode: str | None = None) -> Tensor:
        """p* (B, 3) of this observation alone (no tracking), by `mode` (default `contact_point_mode`)."""
        return self.choose(evidence, self.candidates(evidence), mode)

    def track(
        self, previous: ContactTrack | None, evidence: ContactEvidence, gripper_pose: Tensor
    ) -> ContactTrack:
        """One step of the tracker (`contact.tracking`) from `previous` (None at an episode's first step) with
        this observation's estimates and the gripper's pose (B, 10); the new track's `point` is p*.

        The estimate the tracker holds is the confident points' mean (`confident_mean`, for `topk_mean`); the
        one it follows step by step is `estimate`'s, as with tracking off (`contact.tracking` says why)."""
        candidates = self.candidates(evidence)
        scores, points = candidates
        mode, topk = self.config.contact_point_mode, self.config.contact_topk
        confident = (scores.exp() >= self.config.contact_confidence).sum(dim=1)
        if mode == "topk_mean":
            # Relative to the most probable point: the same weighted mean, which cannot underflow to zero.
            relative = (scores - scores.amax(dim=1, keepdim=True)).exp()
            candidate = confident_mean(points, relative, confident, topk)
        else:
            candidate = rules.contact_point_from_scores(points, scores, mode, topk)
        # The policy sets the band from its dataset's gripper when it is made; still unset here, the 2F-85's.
        band = resolve_band(self.config.tracking_empty_width, self.config.tracking_grasp_width, None)
        return track_contact_point(
            previous,
            self.bound(candidate, evidence, scores),
            confident,
            gripper_pose,
            band.grasp_width,
            self.config.tracking_attach_radius,
            band.empty_width,
            per_step=self.choose(evidence, candidates),
        )

    @torch.no_grad()
    def learn_place(
        self, points: Tensor, normalized: Tensor, rotation: Tensor, labels: Tensor, door: Tensor
    ) -> None:
        """Move the prior's place towards where the labelled p* of the training clouds showing a `door` (B,)
        lies in their door frame, at the training doors' size (with `contact_prior_radius`)."""
        if self.config.contact_prior_radius is None:
            return
        labelled = rules.contact_point_from_labels(points, labels).unsqueeze(1)
        aligned = to_cloud_frame(labelled, points[:, :1], normalized[:, :1], rotation)[:, 0]
        place = aligned * self.size_factors(normalized)[:, None]
        rules.update_running_mean(
            self.references.reference_contact_point, place[door].float().mean(dim=0), REFERENCE_MOMENTUM
        )

    @torch.no_grad()
    def learn_extent(self, normalized: Tensor, scores: Tensor) -> None:
        """Move the reference extent towards half the extent [m] of the confident points along each door axis
        in the training clouds (whole, as a camera saw them; door-normalised) whose confident points are apart
        along every axis (with `contact_extent_bound`)."""
        if self.references.reference_contact_extent is None:
            return
        confident = scores.exp() >= self.config.contact_confidence
        low, high = masked_extents(normalized, confident)
        half = (high - low) / 2
        seen = (half > 0).all(dim=1)  # confident points apart along every axis (none: -inf)
        if seen.any():
            rules.update_running_mean(
                self.references.reference_contact_extent, half[seen].float().mean(dim=0), REFERENCE_MOMENTUM
            )
