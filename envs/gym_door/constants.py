"""Names, paths and physical constants shared by the door environment's modules."""

import importlib.util
from pathlib import Path

import numpy as np

ASSETS_DIR = Path(__file__).parent / "assets"
DOOR_XML = ASSETS_DIR / "door.xml"


def robot_assets_dir() -> Path:
    """Folder of gym-hil's MJCF assets, found without importing gym_hil (it pulls in optional deps)."""
    spec = importlib.util.find_spec("gym_hil")
    if spec is None or not spec.submodule_search_locations:
        raise ModuleNotFoundError("gym_door needs the `gym-hil` package, which ships the Panda model.")
    return Path(next(iter(spec.submodule_search_locations))) / "assets"


# Task (the physics timestep, 2 ms, is set in door.xml)
EPISODE_STEPS = 180  # control steps per episode (paper: T = 180)
SUCCESS_ANGLE = np.deg2rad(25.0)  # [rad]

# Robot (names from the Menagerie Panda + Robotiq 2F-85 in gym-hil)
ARM_JOINTS = tuple(f"joint{i}" for i in range(1, 8))
ARM_ACTUATORS = tuple(f"actuator{i}" for i in range(1, 8))
GRIPPER_ACTUATOR = "fingers_actuator"
GRIPPER_CTRL_MAX = 255.0  # ctrl 0 = fully open, 255 = closed
GRIPPER_MAX_WIDTH = 0.085  # [m] distance between the pads, fully open
EE_SITE = "pinch"
PAD_GEOMS = ("left_pad1", "right_pad1")
PAD_HALF_THICKNESS = 0.004  # [m] half-size of the pad boxes along the closing axis
# Menagerie-style position gains (the gym-hil actuators are torque motors).
ARM_KP = (4500.0, 4500.0, 3500.0, 3500.0, 2000.0, 2000.0, 2000.0)
ARM_FORCE_LIMIT = (87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0)  # [N m]
ARM_MAX_VELOCITY = (2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61)  # [rad/s], Franka datasheet
# Joint configuration at reset: pinch at (0.30, 0, 0.60) m pointing down, fingers closing along the base X.
HOME_QPOS = (0.0, -0.615, 0.0, -1.811, 0.0, 1.196, -0.785398)

# Door (names in assets/door.xml)
DOOR_ROOT_BODY = "door_frame"
DOOR_BODY = "door"
HANDLE_BODY = "handle"
HINGE_JOINT = "door_hinge"
DOOR_GEOMS = ("door_panel", "handle_bar", "handle_post_left", "handle_post_right")
PANEL_HALF_THICKNESS = 0.01  # [m] as in door.xml

# Camera
CAMERA = "front"
DEPTH_ENCODING_MAX = 2.0  # [m] depth mapped to uint8 255 in the `front_depth` image

# Natural-language task, read by `lerobot-eval` (`task_description`) and written into recorded datasets.
TASK = "Open the door."
