"""Feature keys the plugin adds next to LeRobot's own (`lerobot.utils.constants`)."""

OBS_POINT_CLOUD = "observation.point_cloud"
OBS_SCENE_POINT_CLOUD = "observation.scene_point_cloud"
OBS_CONTACT_LABEL = "observation.contact_label"
# Written by the door-pose processor step; never stored in a dataset.
OBS_DOOR_ROTATION = "observation.door_rotation"
