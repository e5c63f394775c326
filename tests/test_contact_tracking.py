"""The contact-point tracker: hold through occlusions, follow the gripper that holds the handle, release."""

import math

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from lerobot_objectcentric.contact.rules import contact_point_from_scores
from lerobot_objectcentric.contact.tracking import confident_mean, track_contact_point
from lerobot_objectcentric.geometry import matrix_to_rot6d

GRASP_WIDTH, RADIUS = 0.03, 0.06


def rot_z(angle: float) -> torch.Tensor:
    c, s = math.cos(angle), math.sin(angle)
    return torch.tensor([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def gripper(position, rotation=None, width: float = 0.085) -> torch.Tensor:
    """(1, 10) state of a gripper at `position` [m] with `rotation` (default identity) and opening `width`."""
    rotation = torch.eye(3) if rotation is None else rotation
    return torch.cat([torch.tensor(position), matrix_to_rot6d(rotation), torch.tensor([width])])[None]


def step(track, candidate, confident, state):
    return track_contact_point(
        track, torch.tensor([candidate]), torch.tensor([confident]), state, GRASP_WIDTH, RADIUS
    )


def empty_step(track, candidate, confident, state):
    """`step` with the 0.5 cm empty width: a gripper shut tighter holds nothing."""
    return track_contact_point(
        track, torch.tensor([candidate]), torch.tensor([confident]), state, GRASP_WIDTH, RADIUS, 0.005
    )


def both_step(track, held, per_step, confident, state):
    """`empty_step` with the two estimates apart: `held` to hold, `per_step` to follow."""
    return track_contact_point(
        track,
        torch.tensor([held]),
        torch.tensor([confident]),
        state,
        GRASP_WIDTH,
        RADIUS,
        0.005,
        per_step=torch.tensor([per_step]),
    )


FAR = gripper([0.0, 0.0, 0.6])


def test_first_step_takes_the_estimate():
    track = step(None, [0.5, 0.1, 0.4], 0, FAR)
    torch.testing.assert_close(track.point, torch.tensor([[0.5, 0.1, 0.4]]))
    assert not track.attached.any()


def test_estimates_with_fewer_confident_points_are_held_off():
    track = step(None, [0.5, 0.1, 0.4], 8, FAR)
    for confident in (7, 1, 0):  # the arm covers more and more of the handle
        track = step(track, [0.5, 0.16, 0.4], confident, FAR)
        torch.testing.assert_close(track.point, torch.tensor([[0.5, 0.1, 0.4]]))
    track = step(track, [0.5, 0.12, 0.4], 9, FAR)  # the handle is back in full view
    torch.testing.assert_close(track.point, torch.tensor([[0.5, 0.12, 0.4]]))


def test_without_any_confident_point_yet_the_per_step_estimate_is_followed():
    """A door the PointNet is unsure of from the first step: no estimate is better evidence than another."""
    track = step(None, [0.5, 0.1, 0.4], 0, FAR)
    track = step(track, [0.52, 0.12, 0.4], 0, FAR)
    torch.testing.assert_close(track.point, torch.tensor([[0.52, 0.12, 0.4]]))
    track = step(track, [0.53, 0.12, 0.4], 2, FAR)
    track = step(track, [0.3, 0.3, 0.3], 0, FAR)  # then the arm hides the handle: held
    torch.testing.assert_close(track.point, torch.tensor([[0.53, 0.12, 0.4]]))


@settings(max_examples=40, deadline=None)
@given(
    angle=st.floats(-math.pi, math.pi),
    move=st.tuples(*[st.floats(-0.3, 0.3)] * 3),
)
def test_a_held_handle_moves_rigidly_with_the_gripper(angle, move):
    p_star = [0.5, 0.1, 0.4]
    track = step(None, p_star, 6, FAR)
    track = step(track, [0.9, 0.9, 0.9], 0, gripper([0.51, 0.1, 0.41], width=0.018))  # closes on the handle
    assert track.attached.all()
    torch.testing.assert_close(track.point, torch.tensor([p_star]))

    rotation, position = rot_z(angle), torch.tensor([0.51, 0.1, 0.41]) + torch.tensor(move)
    track = step(track, [0.9, 0.9, 0.9], 9, gripper(position.tolist(), rotation, width=0.018))
    expected = position + rotation @ (torch.tensor(p_star) - torch.tensor([0.51, 0.1, 0.41]))
    torch.testing.assert_close(track.point[0], expected, atol=1e-6, rtol=0)


def test_a_gripper_closing_away_from_the_handle_holds_nothing():
    track = step(None, [0.5, 0.1, 0.4], 6, FAR)
    track = step(track, [0.5, 0.1, 0.4], 6, gripper([0.5, 0.2, 0.4], width=0.0))
    assert not track.attached.any()


def test_opening_the_gripper_releases_and_reacquires_from_the_cloud():
    track = step(None, [0.5, 0.1, 0.4], 8, FAR)
    track = step(track, [0.5, 0.1, 0.4], 0, gripper([0.5, 0.1, 0.4], width=0.018))
    track = step(track, [0.5, 0.1, 0.4], 0, gripper([0.6, 0.2, 0.4], width=0.018))  # pulls the door
    torch.testing.assert_close(track.point, torch.tensor([[0.6, 0.2, 0.4]]))
    track = step(track, [0.7, 0.3, 0.4], 0, gripper([0.6, 0.2, 0.4], width=0.05))  # lets go
    assert not track.attached.any()
    torch.testing.assert_close(track.point, torch.tensor([[0.6, 0.2, 0.4]]))
    track = step(track, [0.61, 0.21, 0.4], 2, gripper([0.5, 0.0, 0.5]))  # fewer points than before: taken
    torch.testing.assert_close(track.point, torch.tensor([[0.61, 0.21, 0.4]]))


def test_a_gripper_that_closes_past_the_handle_lets_go_of_p_star():
    """A missed grasp closes the fingers fully: p* must not ride along with the empty gripper (seed 1 at
    x 0.65, y 0.3, yaw -30 dragged p* 10 cm off the handle that way)."""

    track = empty_step(None, [0.5, 0.1, 0.4], 9, FAR)
    track = empty_step(track, [0.5, 0.1, 0.4], 5, gripper([0.46, 0.1, 0.4], width=0.015))  # still closing
    assert track.attached.all()
    track = empty_step(track, [0.5, 0.1, 0.4], 3, gripper([0.46, 0.1, 0.4], width=0.0))  # closed on nothing
    assert not track.attached.any()
    track = empty_step(track, [0.51, 0.1, 0.4], 4, gripper([0.40, 0.1, 0.4], width=0.0))  # pulls back empty
    torch.testing.assert_close(track.point, torch.tensor([[0.51, 0.1, 0.4]]))  # the cloud's estimate again


def test_a_gripper_closed_on_nothing_follows_the_moving_door():
    """Fingers shut beside the handle can hook it and pull the door open: the held estimate goes stale, so
    p* follows the per-step estimate, even one resting on fewer points (seed 1 at x 0.65, y 0.3, yaw -30:
    p* held 6 cm behind the opening door, 3-4 of 10 episodes opened; following it, 10 of 10)."""
    track = empty_step(None, [0.5, 0.1, 0.4], 8, FAR)
    shut = gripper([0.45, 0.1, 0.4], width=0.0)  # closed, next to the handle, holding nothing
    for y in (0.11, 0.12, 0.13):  # the handle moves with the door, half hidden by the fingers
        track = empty_step(track, [0.5, y, 0.4], 3, shut)
        torch.testing.assert_close(track.point, torch.tensor([[0.5, y, 0.4]]))
    assert not track.attached.any()
    track = empty_step(track, [0.9, 0.9, 0.9], 0, shut)  # no confident point: nothing to follow
    torch.testing.assert_close(track.point, torch.tensor([[0.5, 0.13, 0.4]]))
    track = empty_step(track, [0.5, 0.2, 0.4], 2, FAR)  # open again: the evidence rule holds as before
    torch.testing.assert_close(track.point, torch.tensor([[0.5, 0.13, 0.4]]))


def test_p_star_follows_the_per_step_estimate_and_holds_the_confident_mean():
    """Held for many steps, p* is the estimate meant to be held (the confident points' mean); followed step by
    step (nothing confident yet, or closed on nothing) it is the per-step estimate, as with tracking off: the
    confident mean there moved 2.8 cm along handle-pull's bar between steps (issue 38)."""
    track = both_step(None, [0.9, 0.9, 0.9], [0.5, 0.1, 0.4], 0, FAR)  # nothing confident: followed
    torch.testing.assert_close(track.point, torch.tensor([[0.5, 0.1, 0.4]]))
    track = both_step(track, [0.9, 0.9, 0.9], [0.51, 0.1, 0.4], 0, FAR)
    torch.testing.assert_close(track.point, torch.tensor([[0.51, 0.1, 0.4]]))
    track = both_step(track, [0.5, 0.12, 0.4], [0.5, 0.16, 0.4], 8, FAR)  # the first confident estimate: held
    torch.testing.assert_close(track.point, torch.tensor([[0.5, 0.12, 0.4]]))
    track = both_step(track, [0.5, 0.13, 0.4], [0.5, 0.17, 0.4], 8, FAR)  # as many points: held, replaced
    torch.testing.assert_close(track.point, torch.tensor([[0.5, 0.13, 0.4]]))
    track = both_step(track, [0.9, 0.9, 0.9], [0.8, 0.8, 0.8], 2, FAR)  # fewer: the held one stays
    torch.testing.assert_close(track.point, torch.tensor([[0.5, 0.13, 0.4]]))
    shut = gripper([0.45, 0.1, 0.4], width=0.0)  # closed on nothing: the door may move, p* follows
    for y in (0.11, 0.12):
        track = both_step(track, [0.5, y + 0.03, 0.4], [0.5, y, 0.4], 3, shut)
        torch.testing.assert_close(track.point, torch.tensor([[0.5, y, 0.4]]))
    assert not track.attached.any()


def test_a_first_confident_estimate_is_held():
    track = both_step(None, [0.5, 0.12, 0.4], [0.5, 0.16, 0.4], 5, FAR)
    torch.testing.assert_close(track.point, torch.tensor([[0.5, 0.12, 0.4]]))


def test_batch_rows_are_tracked_independently():
    states = torch.cat([FAR, gripper([0.5, 0.1, 0.4], width=0.018)])
    track = track_contact_point(
        None, torch.tensor([[0.5, 0.1, 0.4]] * 2), torch.tensor([5, 5]), states, GRASP_WIDTH, RADIUS
    )
    track = track_contact_point(
        track, torch.tensor([[0.2, 0.2, 0.2]] * 2), torch.tensor([9, 9]), states, GRASP_WIDTH, RADIUS
    )
    assert track.attached.tolist() == [False, True]
    torch.testing.assert_close(track.point, torch.tensor([[0.2, 0.2, 0.2], [0.5, 0.1, 0.4]]))


def test_a_new_batch_size_starts_a_new_track():
    track = step(None, [0.5, 0.1, 0.4], 8, FAR)
    states = torch.cat([FAR, FAR])
    new = track_contact_point(
        track, torch.tensor([[0.2, 0.2, 0.2]] * 2), torch.tensor([0, 0]), states, GRASP_WIDTH, RADIUS
    )
    torch.testing.assert_close(new.point, torch.tensor([[0.2, 0.2, 0.2]] * 2))


@pytest.mark.parametrize(
    ("candidate", "confident", "state", "match"),
    [
        (torch.zeros(3), torch.zeros(1), FAR, "candidate"),
        (torch.zeros(1, 3), torch.zeros(2), FAR, "confident"),
        (torch.zeros(1, 3), torch.zeros(1), torch.zeros(1, 9), "gripper_pose"),
    ],
)
def test_bad_shapes_are_clear_errors(candidate, confident, state, match):
    with pytest.raises(ValueError, match=match):
        track_contact_point(None, candidate, confident, state, GRASP_WIDTH, RADIUS)


def test_a_per_step_estimate_of_another_shape_is_a_clear_error():
    with pytest.raises(ValueError, match="per_step"):
        track_contact_point(
            None, torch.zeros(1, 3), torch.zeros(1), FAR, GRASP_WIDTH, RADIUS, per_step=torch.zeros(2, 3)
        )


def test_confident_mean_is_topk_mean_with_few_confident_points_and_averages_all_of_many():
    generator = torch.Generator().manual_seed(0)
    points = torch.rand(2, 64, 3, generator=generator)
    probabilities = torch.rand(2, 64, generator=generator) * 0.4
    probabilities[1, :40] = 0.99  # a well-seen bar: 40 confident points
    confident = (probabilities >= 0.5).sum(dim=1)
    mean = confident_mean(points, probabilities, confident, topk=8)
    torch.testing.assert_close(
        mean[0], contact_point_from_scores(points[:1], probabilities[:1].log(), "topk_mean", 8)[0]
    )
    torch.testing.assert_close(mean[1], points[1, :40].mean(dim=0))
