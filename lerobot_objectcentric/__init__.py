"""Object-centric imitation learning for LeRobot.

Importing this package registers everything the plugin adds to LeRobot: the `door` env config, the
`objectcentric_act` and `dp3` policy types and their processor steps.
"""

from lerobot_objectcentric import env_config, processors  # noqa: F401
from lerobot_objectcentric.policies import dp3, objectcentric_act  # noqa: F401
