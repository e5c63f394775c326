"""Seeing what a door policy sees: `lerobot-door-visualize` (overlay video, Figure 4-4 strip, Rerun file)
and training curves with validation loss (`python -m lerobot_objectcentric.visualize.curves`)."""
