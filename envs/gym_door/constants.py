"""Names, paths and physical constants shared by the door environment's modules."""

from pathlib import Path

import numpy as np

ASSETS_DIR = Path(__file__).parent / "assets"
DOOR_XML = ASSETS_DIR / "door.xml"


# Task (the physics timestep, 2 ms, is set in door.xml)
EPISODE_STEPS = 180  # control steps per episode (paper: T = 180)
SUCCESS_ANGLE = np.deg2rad(25.0)  # [rad]

# Gripper: the Robotiq 2F-85 (Menagerie names), the same on every arm; the arms are in `gym_door.robots`.
GRIPPER_ACTUATOR = "fingers_actuator"
GRIPPER_CTRL_MAX = 255.0  # ctrl 0 = fully open, 255 = closed
GRIPPER_MAX_WIDTH = 0.085  # [m] distance between the pads, fully open
EE_SITE = "pinch"
PAD_GEOMS = ("left_pad1", "right_pad1")
PAD_HALF_THICKNESS = 0.004  # [m] half-size of the pad boxes along the closing axis

# Door (names in assets/door.xml)
DOOR_ROOT_BODY = "door_frame"
DOOR_BODY = "door"
HANDLE_BODY = "handle"
HINGE_JOINT = "door_hinge"
DOOR_GEOMS = ("door_panel", "handle_bar", "handle_post_left", "handle_post_right")
PANEL_HALF_THICKNESS = 0.01  # [m] as in door.xml

# Camera
CAMERA = "front"
# Geom groups the renders draw (Menagerie's convention for the arms: 2 visual, 3 collision).
SCENE_GEOM_GROUP = 0  # door frame, door
FLOOR_GEOM_GROUP = 1  # the floor, apart so that the clouds-only pass can leave it out (`rendering`)
VISUAL_GEOM_GROUP = 2  # the colour pass
SENSING_GEOM_GROUP = 3  # the depth + segmentation pass: collision geoms (or their stand-ins, `mesh_lod`)
HIDDEN_GEOM_GROUP = 5  # drawn by no pass
DEPTH_ENCODING_MAX = 2.0  # [m] depth mapped to uint8 255 in the `front_depth` image

# Natural-language task, read by `lerobot-eval` (`task_description`) and written into recorded datasets.
TASK = "Open the door."
