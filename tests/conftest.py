"""Shared set-up. Rendering is headless (EGL) and nothing may reach the internet.

LeRobot and huggingface_hub read their environment variables at import time, so they are set here, before
any test module imports them.
"""

import os
import tempfile

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ.setdefault("HF_HUB_DISABLE_TELEMETRY", "1")
os.environ.setdefault("HF_LEROBOT_HOME", tempfile.mkdtemp(prefix="lerobot_home_"))
# Decimated arm meshes (`gym_door.mesh_lod`) are cached here, not in the user's ~/.cache.
os.environ.setdefault("GYM_DOOR_CACHE", tempfile.mkdtemp(prefix="gym_door_cache_"))

# The local Hub server (`tests/hub_server/`) used by the push/pull tests.
pytest_plugins = ["hub_server.fixtures"]
