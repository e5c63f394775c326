"""The band of gripper openings that the contact tracker reads as "closed on something", per gripper.

The tracker (`contact.tracking`) attaches p* to a gripper near it whose opening (the state's last entry) lies
in [empty_width, grasp_width): below `empty_width` the gripper is shut on nothing, at `grasp_width` and above it
is open. What a gripper reads shut on nothing depends on the gripper: the Robotiq 2F-85 of the door world reads
< 0.5 cm, the Sawyer's claws in MetaWorld 29.7 mm (the distance between the claw bodies, which stop short of
each other), inside the 2F-85's band, so with the 2F-85's band p* rode with the Sawyer's empty claws.

The band follows the gripper the data was recorded with: a dataset's `robot_type` (which both recorders write,
and which LeRobot keeps in `meta/info.json` through saves, merges and the Hub) names it in `GRIPPER_BANDS`, and
the policy takes the band from there at training when `tracking_empty_width` / `tracking_grasp_width` are left
unset (`ObjectCentricACTConfig.apply_gripper_band`). Datasets recorded before this carry their `robot_type`
already: nothing needs recording again.
"""

import logging
from dataclasses import dataclass


@dataclass(frozen=True)
class GripperBand:
    """Openings [m] between which a gripper counts as closed on something (`contact.tracking`).

    Args:
        empty_width: Opening below which the shut gripper holds nothing; >= 0.
        grasp_width: Opening below which the gripper counts as closed; > empty_width.
    """

    empty_width: float
    grasp_width: float

    def __post_init__(self):
        if not self.grasp_width > 0.0:
            raise ValueError(f"`tracking_grasp_width` must be > 0 [m], got {self.grasp_width}.")
        if not 0.0 <= self.empty_width < self.grasp_width:
            raise ValueError(
                "`tracking_empty_width` must be in [0, tracking_grasp_width), got "
                f"{self.empty_width} (tracking_grasp_width {self.grasp_width})."
            )


# The door world's Robotiq 2F-85 (on the Panda and the UR5e alike): shut on the 2.4 cm handle bar it reads
# 1.4-1.9 cm, shut on nothing < 0.5 cm, open 8.5 cm. The tracker's band before there was one per gripper.
ROBOTIQ_2F85 = GripperBand(empty_width=0.005, grasp_width=0.03)
# MetaWorld's Sawyer: shut on nothing its claws read 29.7 mm, steady, in all five tasks (the closing transient
# dips to 26.3 mm first; `benchmarks/gripper_band.py`); the shut pads leave a gap, so an object wider than it
# reads more. MetaWorld's scripted policies never close the claws on these tasks' objects (they push, hook, or
# pull with open claws), so the band's top is not measured on a grasp; 3.5 cm left p* 2 mm (median) from the
# label over the 40 handle-pull demonstrations, against 39 mm with the 2F-85's band.
SAWYER_CLAWS = GripperBand(empty_width=0.031, grasp_width=0.035)
DEFAULT_GRIPPER_BAND = ROBOTIQ_2F85  # a dataset without a known `robot_type`, or no dataset
# A dataset's `robot_type` -> the band of its gripper.
GRIPPER_BANDS: dict[str, GripperBand] = {"panda": ROBOTIQ_2F85, "ur5e": ROBOTIQ_2F85, "sawyer": SAWYER_CLAWS}


def gripper_band(robot_type: str | None) -> GripperBand:
    """The band of `robot_type`'s gripper (`GRIPPER_BANDS`); `DEFAULT_GRIPPER_BAND` for None or an unknown one."""
    if robot_type is None:
        return DEFAULT_GRIPPER_BAND
    band = GRIPPER_BANDS.get(robot_type)
    if band is None:
        logging.warning(
            f"No gripper band for robot_type {robot_type!r} (known: {sorted(GRIPPER_BANDS)}): the contact "
            f"tracker uses the 2F-85's {DEFAULT_GRIPPER_BAND}; set `--policy.tracking_empty_width` and "
            "`--policy.tracking_grasp_width` for this gripper."
        )
        return DEFAULT_GRIPPER_BAND
    return band


def resolve_band(empty_width: float | None, grasp_width: float | None, robot_type: str | None) -> GripperBand:
    """The tracker's band: the widths [m] that are set, the others (None) from `robot_type`'s gripper; checked
    as a pair (the errors name the `tracking_*` field)."""
    band = gripper_band(robot_type) if empty_width is None or grasp_width is None else None
    return GripperBand(
        empty_width=band.empty_width if empty_width is None else empty_width,
        grasp_width=band.grasp_width if grasp_width is None else grasp_width,
    )
