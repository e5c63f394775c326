"""Shared set-up. Rendering is headless (EGL) and nothing may reach the internet.

LeRobot and huggingface_hub read their environment variables at import time, so they are set here, before
any test module imports them.
"""

import os
import tempfile
from pathlib import Path

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ.setdefault("HF_HUB_DISABLE_TELEMETRY", "1")
os.environ.setdefault("HF_LEROBOT_HOME", tempfile.mkdtemp(prefix="lerobot_home_"))
# Decimated arm meshes (`gym_door.mesh_lod`) are cached here, not in the user's ~/.cache.
os.environ.setdefault("GYM_DOOR_CACHE", tempfile.mkdtemp(prefix="gym_door_cache_"))

# The local Hub server (`tests/hub_server/`) used by the push/pull tests.
pytest_plugins = ["hub_server.fixtures"]


@pytest.fixture(scope="session")
def tiny_objectcentric_benchmark(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """The `tiny` benchmark of objectcentric_act on variation 1, run once through the local launcher.

    Each run pays a dozen fresh Pythons that import LeRobot (about 10 s of CPU each here), so the slow tests
    that need such a run share this one; they read it, or copy it before they add to it.

    Returns:
        (dataset root, results folder).
    """
    from lerobot_objectcentric.benchmark import run as benchmark
    from lerobot_objectcentric.benchmark.config import BenchmarkConfig

    base = tmp_path_factory.mktemp("tiny_objectcentric_benchmark")
    dataset, results = base / "dataset", base / "results"
    benchmark.run(
        BenchmarkConfig(
            preset="tiny",
            output_dir=str(results),
            policies=["objectcentric_act"],
            variations=[1],
            dataset_root=str(dataset),
        )
    )
    return dataset, results
