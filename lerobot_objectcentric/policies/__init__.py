"""LeRobot policy types added by the plugin, one sub-package each."""
