"""The contact-point estimator on its own: its settings, the policy's copy of them, and its rules."""

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from lerobot_objectcentric.contact import ContactEvidence, ContactPointConfig, ContactPointEstimator, rules
from lerobot_objectcentric.geometry import door_rotations, normalize_cloud
from lerobot_objectcentric.policies.objectcentric_act import ObjectCentricACTConfig


def test_the_policy_config_holds_the_estimators_settings_with_its_defaults():
    """The policy's flat fields are the estimator's, by name and default (one source of defaults)."""
    assert ContactPointConfig.of(ObjectCentricACTConfig(device="cpu")) == ContactPointConfig()


@pytest.mark.parametrize(
    ("overrides", "match"),
    [
        ({"contact_point_mode": "mean"}, "contact_point_mode"),
        ({"contact_topk": 0}, "contact_topk"),
        ({"contact_prior_radius": 0.0}, "contact_prior_radius"),
        ({"contact_prior_max_door_scale": 0.5}, "contact_prior_max_door_scale"),
        ({"contact_min_standoff": -0.01}, "contact_min_standoff"),
        ({"vote_axes": "xx"}, "vote_axes"),
        ({"contact_confidence": 0.0}, "contact_confidence"),
        ({"tracking_attach_radius": 0.0}, "tracking_attach_radius"),
        ({"tracking_empty_width": 0.05, "tracking_grasp_width": 0.03}, "tracking_empty_width"),
        ({"tracking_empty_width": -0.01}, "tracking_empty_width"),
        ({"tracking_grasp_width": 0.0}, "tracking_grasp_width"),
    ],
)
def test_bad_settings_are_rejected_naming_the_field(overrides, match):
    with pytest.raises(ValueError, match=match):
        ContactPointConfig(**overrides)


class NoReferences:
    """An untrained policy's references: NaN where the feature is on."""

    reference_door_height = torch.tensor(float("nan"))
    reference_door_width = torch.tensor(float("nan"))
    reference_contact_point = torch.full((3,), float("nan"))
    reference_contact_extent = torch.full((3,), float("nan"))


def door(generator: torch.Generator) -> torch.Tensor:
    """(1, N, 3) a panel's face, as a camera sees it (5 mm of noise), with a bar 8 cm in front of it.

    A face thicker than the face search's 1 cm slab (`gym_door.panel_face`) has no one plane: with 2 cm, a slab
    turned 6 deg could hold the most of 200 random points, and the panel's edges then stood out as handle."""
    panel = (torch.rand(200, 3, generator=generator) - 0.5) * torch.tensor([0.005, 0.45, 0.8])
    bar = torch.rand(40, 1, generator=generator)
    handle = torch.cat([torch.full_like(bar, 0.08), 0.09 + 0.12 * bar, torch.zeros_like(bar)], dim=1)
    return torch.cat([panel, handle])[None] + torch.tensor([0.6, 0.0, 0.5])


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 2**16), mode=st.sampled_from(["argmax", "topk_mean"]))
def test_without_references_or_votes_p_star_is_the_papers_rule_on_points_off_the_panel(seed, mode):
    """Untrained (no prior, no bound) and without votes, p* is the mode's point of the scores, the panel's
    points left out while the handle stands out of it."""
    generator = torch.Generator().manual_seed(seed)
    points = door(generator)
    rotation = door_rotations(points)
    normalized = normalize_cloud(points, rotation, "box")
    scores = torch.randn(points.shape[:2], generator=generator)
    estimator = ContactPointEstimator(ContactPointConfig(contact_point_mode=mode), NoReferences())
    p_star = estimator.estimate(ContactEvidence(points, normalized, rotation, scores))
    standing = rules.out_of_panel(normalized, 0.03)
    assert standing.sum() == 40  # the bar's points
    expected = rules.contact_point_from_scores(points, scores.masked_fill(~standing, -torch.inf), mode, 8)
    torch.testing.assert_close(p_star, expected)


def test_the_tracker_holds_the_confident_mean_and_follows_the_estimate_of_tracking_off():
    """All 40 bar points confident, the 8 most probable at one end: the held estimate is the confident points'
    mean (mid-bar), the one p* follows while the gripper is closed on nothing is `estimate`'s (the top 8 at the
    end), the estimate of tracking off, not the confident mean, which moved along handle-pull's bar (issue 38)."""
    points = door(torch.Generator().manual_seed(0))
    rotation = door_rotations(points)
    normalized = normalize_cloud(points, rotation, "box")
    probabilities = torch.full(points.shape[:2], 0.01)
    probabilities[0, 200:] = 0.6 + 0.39 * (points[0, 200:, 1] - 0.09) / 0.12  # 0.6-0.99 along the bar
    scores = probabilities.log()
    evidence = ContactEvidence(points, normalized, rotation, scores)
    estimator = ContactPointEstimator(ContactPointConfig(tracking_empty_width=0.005), NoReferences())
    bar = points[0, 200:]
    per_step = estimator.estimate(evidence)
    assert (per_step[0] - bar.mean(dim=0)).norm() > 0.03  # the two estimates are apart

    def gripper(width):
        return torch.cat([torch.tensor([0.2, 0.0, 0.9, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0]), torch.tensor([width])])

    track = estimator.track(None, evidence, gripper(0.085)[None])  # open: the estimate to hold
    weights = probabilities[0, 200:, None]
    torch.testing.assert_close(track.point[0], (weights * bar).sum(0) / weights.sum())
    track = estimator.track(track, evidence, gripper(0.0)[None])  # shut on nothing, far from p*: followed
    assert not track.attached.any()
    torch.testing.assert_close(track.point, per_step)
