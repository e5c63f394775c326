"""Hub side: model cards, verified checkpoint loading and the LeRobot dataset back-port."""
