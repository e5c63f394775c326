"""Keeping the contact point p* while the arm hides the handle (an inference-time addition to the paper).

The paper re-estimates p* from every observation. With the camera behind the arm (e.g. the default camera
turned 30 deg towards the robot), the approaching gripper hides the handle bar: within a few control steps
no door point is a confident contact any more, and the PointNet's best guess lands on the panel 6-26 cm
away. The door, though, only moves when the gripper holds its handle, so p* can be carried through the
occlusion:

- Before the grasp the door is still: p* is the estimate made with the most confident points seen so far;
  a new estimate replaces it only when it rests on at least as many (the handle is at least as visible).
  While no estimate has had a confident point (a door the PointNet is unsure of from the start), p* is
  the per-step estimate, as in the paper.
- Once the gripper has closed (opening below `grasp_width`) within `attach_radius` of p*, p* moves rigidly
  with the gripper, whose pose the state gives exactly; it is released where the gripper opens again, or
  closes past `empty_width` (on nothing: it missed or lost the handle), and the next estimate with a
  confident point takes over.
- A gripper closed on nothing may still move the door (its fingers hook the handle and pull), so while it
  is closed and holds no p*, p* is the per-step estimate whenever that has a confident point: holding an
  estimate is only safe while the door is still.

Two estimates of each observation go in, one for each way p* is taken. The one held for many steps is the
confident points' mean (`confident_mean`): the top `contact_topk` of 40 near-1 points along a well-seen bar are
an arbitrary subset, up to 4 cm to one side, and holding it would keep that error. Where p* follows each step
(no confident point yet; closed holding nothing) it is the per-step estimate of tracking off
(`contact_point_mode`, extent bound): there the confident points' mean moves with whichever points the claws
leave in view, 2.8 cm along handle-pull's bar between steps, where the Sawyer's claws shut on nothing beside
the handle for most of the episode (issue 38: seed 0's checkpoint opened 43 of 50 episodes with the confident
mean there, 48 with the per-step estimate).

All functions are pure: the policy keeps the returned `ContactTrack` between calls and drops it at reset.
"""

from dataclasses import dataclass

import torch
from torch import Tensor

from lerobot_objectcentric.geometry import rot6d_to_matrix


@dataclass(frozen=True)
class ContactTrack:
    """The tracked contact point of a batch of episodes.

    Attributes:
        point: (B, 3) p* in the base frame [m].
        evidence: (B,) confident points of the estimate `point` came from (1 after a release).
        attached: (B,) whether p* moves with the gripper.
        offset: (B, 3) p* in the gripper frame while attached [m].
    """

    point: Tensor
    evidence: Tensor
    attached: Tensor
    offset: Tensor


def confident_mean(points: Tensor, probabilities: Tensor, confident: Tensor, topk: int) -> Tensor:
    """Probability-weighted mean of each cloud's `max(topk, confident)` most probable points (B, 3) [m].

    The tracker's estimate: with `confident <= topk` it is `topk_mean`; a well-seen handle can have 40
    confident points along its bar, and the top `topk` of those, all near probability 1, are an arbitrary
    subset that lands up to 4 cm to one side, which holding the estimate would then keep.

    Args:
        points: (B, N, 3) cloud [m]. probabilities: (B, N) contact probabilities.
        confident: (B,) number of confident points per cloud. topk: fewest points averaged.
    """
    rank = probabilities.argsort(dim=1, descending=True).argsort(dim=1)
    weights = probabilities * (rank < confident.clamp_min(topk)[:, None])
    return (weights.unsqueeze(-1) * points).sum(dim=1) / weights.sum(dim=1, keepdim=True).clamp_min(1e-12)


def track_contact_point(
    track: ContactTrack | None,
    candidate: Tensor,
    confident: Tensor,
    gripper_pose: Tensor,
    grasp_width: float,
    attach_radius: float,
    empty_width: float = 0.0,
    per_step: Tensor | None = None,
) -> ContactTrack:
    """One step of the contact-point tracker.

    Args:
        track: The previous step's track, or None at the first step of an episode (or a new batch size).
        candidate: (B, 3) this observation's p* from the PointNet to hold [m] (the estimator's: the confident
            points' mean, `confident_mean`); taken where it rests on a confident point and p* is not followed.
        confident: (B,) number of door points whose contact probability passes the confidence threshold.
        gripper_pose: (B, 10) the state: gripper position, rot6d and opening in the base frame [m].
        grasp_width: Opening [m] below which the gripper counts as closed on the handle.
        attach_radius: Largest distance [m] between p* and the gripper at which a closing gripper holds it.
        empty_width: Opening [m] below which the closed gripper holds nothing (fingers past the handle).
        per_step: (B, 3) this observation's p* to follow [m] (the estimator's: that of tracking off), taken
            while no estimate has had a confident point and while the gripper is closed holding no p*. None:
            `candidate`.

    Returns:
        The new track; its `point` is the p* to use.
    """
    if candidate.ndim != 2 or candidate.shape[-1] != 3:
        raise ValueError(f"candidate must be (B, 3), got {tuple(candidate.shape)}")
    if confident.shape != candidate.shape[:1] or gripper_pose.shape != (candidate.shape[0], 10):
        raise ValueError(
            f"confident must be ({candidate.shape[0]},) and gripper_pose ({candidate.shape[0]}, 10), got "
            f"{tuple(confident.shape)} and {tuple(gripper_pose.shape)}"
        )
    per_step = candidate if per_step is None else per_step
    if per_step.shape != candidate.shape:
        raise ValueError(f"per_step must be {tuple(candidate.shape)}, got {tuple(per_step.shape)}")
    if track is None or track.point.shape != candidate.shape:
        no = torch.zeros(candidate.shape[0], dtype=torch.bool, device=candidate.device)
        point = torch.where((confident > 0)[:, None], candidate, per_step)
        return ContactTrack(point, confident, no, torch.zeros_like(candidate))
    position, rotation = gripper_pose[:, :3], rot6d_to_matrix(gripper_pose[:, 3:9])
    # Closed on something: a gripper that missed the handle closes fully and must not carry p* along.
    closed = (gripper_pose[:, 9] < grasp_width) & (gripper_pose[:, 9] >= empty_width)
    released = track.attached & ~closed
    # Where the gripper let go is known exactly: any estimate with a confident point may replace it.
    evidence = torch.where(released, torch.ones_like(track.evidence), track.evidence)
    grasps = ~track.attached & closed & ((track.point - position).norm(dim=-1) < attach_radius)
    attached = (track.attached & closed) | grasps
    # p* in the gripper frame, fixed at the step the gripper closes on it.
    new_offset = (rotation.transpose(-1, -2) @ (track.point - position).unsqueeze(-1)).squeeze(-1)
    offset = torch.where(grasps[:, None], new_offset, track.offset)
    held = position + (rotation @ offset.unsqueeze(-1)).squeeze(-1)
    # Until some estimate rests on a confident point (evidence 0), p* follows the per-step estimate; so it
    # does while the gripper is closed on nothing (the door may be moving).
    shut = (gripper_pose[:, 9] < grasp_width) & (confident > 0)
    better = ~attached & ((confident >= evidence) | shut)
    # Followed (no confident point: evidence was 0 too; or shut), the per-step estimate; else it is held.
    followed = better & (shut | (confident == 0))
    fresh = torch.where(followed[:, None], per_step, candidate)
    point = torch.where(attached[:, None], held, torch.where(better[:, None], fresh, track.point))
    evidence = torch.where(better, confident, evidence)
    return ContactTrack(point, evidence, attached, offset)
