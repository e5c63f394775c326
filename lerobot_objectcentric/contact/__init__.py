"""The contact point p*: from the PointNet's scores and votes to the point the contact frame is placed at.

`ContactPointEstimator` (`estimator`) applies the rules (`rules`, pure functions) with the settings of
`ContactPointConfig` (`config`) and carries p* through occlusions (`tracking`), with the band of gripper
openings its gripper reads closed on something (`gripper`). The policy, the contact-error
benchmark and the visualiser all take p* from the policy's one estimator.
"""

from lerobot_objectcentric.contact.config import CONTACT_POINT_MODES, DOOR_AXES, ContactPointConfig
from lerobot_objectcentric.contact.estimator import ContactEvidence, ContactPointEstimator
from lerobot_objectcentric.contact.gripper import GRIPPER_BANDS, GripperBand, gripper_band
from lerobot_objectcentric.contact.rules import contact_point_from_labels, contact_point_from_scores
from lerobot_objectcentric.contact.tracking import ContactTrack

__all__ = [
    "CONTACT_POINT_MODES",
    "DOOR_AXES",
    "GRIPPER_BANDS",
    "ContactEvidence",
    "ContactPointConfig",
    "ContactPointEstimator",
    "ContactTrack",
    "GripperBand",
    "contact_point_from_labels",
    "contact_point_from_scores",
    "gripper_band",
]
