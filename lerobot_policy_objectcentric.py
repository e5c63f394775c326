"""Discovery shim: LeRobot's CLIs import this module by the distribution's name, which registers the plugin."""

import lerobot_objectcentric  # noqa: F401
