"""Scripted experts that replace MetaWorld's own where its motion is one a policy cannot imitate.

`expert_policy(env)` is what the recorder runs: MetaWorld's scripted policy (`env.expert_policy`, LeRobot's
`TASK_POLICY_MAPPING`) for every task except those in `EXPERTS`.
"""

from typing import Any

import numpy as np
import numpy.typing as npt
from metaworld.policies.action import Action
from metaworld.policies.policy import move
from metaworld.policies.sawyer_handle_pull_v3_policy import SawyerHandlePullV3Policy


class SmoothHandlePullV3Policy(SawyerHandlePullV3Policy):
    """handle-pull-v3 in one smooth, monotone motion: approach, descend in front of the grip, move the closed
    claws against its front, and lift with it at a steady, slow speed.

    Why (issue 38): MetaWorld's policy returns the scalar `pos_handle[2]` for its descent (`_desired_pos`),
    broadcast to all three axes, and lifts towards a target 10 cm above the grip at full speed. The pads slip
    up the grip (the lever follows the hand at 30-50% of its speed above ~2 mm per step), the hand rises past
    it, jumps forward and down, and lifts again: the lever goes up 1.5-2 cm a cycle, 44-53 downward steps
    > 3 mm an episode. A policy trained on the mean of those motions stays beside the lever.

    The lever can only be lifted by friction: the closed pads are vertical plates (4.5 cm above and below the
    `hand` body, their back face 2.0-2.3 cm behind it), so nothing of the gripper gets under the 2.2 cm grip.
    Here the hand descends `Y_FRONT` in front of `handleRight` (on the grip's axis in x-y, 1.4 cm above it),
    the pads clear of the grip, to `Z_LOW`; once it has stopped descending (a pad dragged down the grip
    presses the lever below its rest) it moves back to `Y_TUCK`, the back pad pressed into the grip, and
    lifts at `LIFT_SPEED`, slow enough that the pads barely slip; the speed falls to 0 as the hand slips up
    towards the grip's axis. A hand that slips past the gate backs out at its height and grips again.
    Stateless like MetaWorld's policies (the hand's velocity is the difference of the two frames in
    MetaWorld's observation).
    """

    # [m] the `hand` body relative to `handleRight`
    Y_FRONT = -0.055  # while it descends: the back pad 1 cm in front of the grip
    Y_TUCK = -0.03  # while it lifts: the back pad pressed into the grip
    Z_LOW = -0.005  # the bottom of the descent: the pads reach 3.6 cm below the grip's axis
    LOW_GATE = 0.01  # above Z_LOW: low enough to tuck
    LIFT_GATE = 0.03  # above Z_LOW, tucked: still lifting (higher, the pads would slide over the axis)
    Z_SLOW = 0.015  # the hand this high above `handleRight` (the pads slipped up the grip): lift slower ...
    TOP_MARGIN = 0.005  # ... to 0 this far above the gate, so a hand that slips past it grips again
    BAND = 0.01  # (x, y) tolerance of "in front of the grip"
    GLIDE = 3.0  # the descent's cone: height above Z_LOW per metre of (x, y) still to go
    STOPPED = -0.001  # [m per step] the hand's z velocity above which it has stopped descending
    LIFT_SPEED = 0.3  # MetaWorld action of the lift (about 3 mm per step)
    P_GAIN = 25.0  # MetaWorld's (`SawyerHandlePullV3Policy.get_action`)

    def get_action(self, obs: npt.NDArray[np.float64]) -> npt.NDArray[np.float32]:
        """MetaWorld's `get_action` with the hand's velocity (`obs[:3] - obs[18:21]`, this frame and the
        previous one) passed to `_desired_pos`."""
        o_d = self._parse_obs(obs)
        o_d["hand_velocity"] = obs[:3] - obs[18:21]
        action = Action({"delta_pos": np.arange(3), "grab_effort": 3})
        action["delta_pos"] = move(o_d["hand_pos"], to_xyz=self._desired_pos(o_d), p=self.P_GAIN)
        action["grab_effort"] = self._grab_effort(o_d)
        return action.array

    @classmethod
    def _desired_pos(cls, o_d: dict[str, npt.NDArray[np.float64]]) -> npt.NDArray[Any]:
        hand, handle = o_d["hand_pos"], o_d["handle_pos"]
        rel = hand - handle
        # 0 in front of the grip, 1 pressed into it.
        tucked = float(np.clip((rel[1] - cls.Y_FRONT) / (cls.Y_TUCK - cls.Y_FRONT), 0.0, 1.0))
        beside = abs(rel[0]) < cls.BAND and cls.Y_FRONT - cls.BAND < rel[1] < cls.Y_TUCK + cls.BAND
        gate = cls.Z_LOW + cls.LOW_GATE + (cls.LIFT_GATE - cls.LOW_GATE) * tucked
        settled = tucked > 0.0 or o_d.get("hand_velocity", np.zeros(3))[2] > cls.STOPPED
        if beside and rel[2] < gate and settled:
            # Low in front of the grip: press into it, then lift at a steady speed (friction carries it).
            top = cls.Z_LOW + cls.LIFT_GATE + cls.TOP_MARGIN
            speed = cls.LIFT_SPEED * float(np.clip((top - rel[2]) / (top - cls.Z_SLOW), 0.0, 1.0))
            target = handle + np.array([0.0, cls.Y_TUCK, 0.0])
            target[2] = (1.0 - tucked) * (handle[2] + cls.Z_LOW) + tucked * (hand[2] + speed / cls.P_GAIN)
            return target
        # Approach and descend in front of the grip inside a cone: never higher than the hand is (a hand
        # backing out of the grip holds its height), lower as the (x, y) error shrinks.
        front = np.array([0.0, cls.Y_FRONT, cls.Z_LOW])
        xy_to_go = float(np.linalg.norm(rel[:2] - front[:2]))
        cone = cls.GLIDE * max(0.0, xy_to_go - cls.BAND / 2)
        return handle + front + np.array([0.0, 0.0, min(cone, max(0.0, rel[2] - cls.Z_LOW))])


EXPERTS: dict[str, type] = {"handle-pull-v3": SmoothHandlePullV3Policy}


def expert_policy(env: Any) -> Any:
    """The scripted policy the recorder runs in `env` (a `MetaworldPointcloudEnv`): ours where `EXPERTS` has
    one for its task, else MetaWorld's own (`env.expert_policy`)."""
    cls = EXPERTS.get(env.task)
    return env.expert_policy if cls is None else cls()
