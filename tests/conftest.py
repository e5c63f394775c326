"""Shared set-up. Rendering is headless (EGL) and nothing may reach the internet.

LeRobot and huggingface_hub read their environment variables at import time, so they are set here, before
any test module imports them.
"""

import atexit
import os
import shutil
import tempfile
from pathlib import Path

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ.setdefault("HF_HUB_DISABLE_TELEMETRY", "1")


def _temporary_dir(variable: str, prefix: str) -> None:
    """Point `variable` at a fresh temporary folder, removed when the process that made it exits (the xdist
    workers inherit the controller's), unless the caller set it: test runs leave nothing in /tmp."""
    if variable not in os.environ:
        os.environ[variable] = path = tempfile.mkdtemp(prefix=prefix)
        atexit.register(shutil.rmtree, path, ignore_errors=True)


_temporary_dir("HF_LEROBOT_HOME", "lerobot_home_")
# Decimated arm meshes (`gym_door.mesh_lod`) are cached here, not in the user's ~/.cache.
_temporary_dir("GYM_DOOR_CACHE", "gym_door_cache_")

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
