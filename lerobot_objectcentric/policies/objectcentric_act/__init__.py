"""Object-centric ACT: contact-frame action chunking with PointNet contact segmentation (paper section 3)."""

from lerobot_objectcentric.policies.objectcentric_act.configuration_objectcentric_act import (
    ObjectCentricACTConfig,
)
from lerobot_objectcentric.policies.objectcentric_act.modeling_objectcentric_act import ObjectCentricACTPolicy
from lerobot_objectcentric.policies.objectcentric_act.processor_objectcentric_act import (
    make_objectcentric_act_pre_post_processors,
)

__all__ = ["ObjectCentricACTConfig", "ObjectCentricACTPolicy", "make_objectcentric_act_pre_post_processors"]
