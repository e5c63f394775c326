"""The wheel holds every package and the training presets, and the installed copy finds its presets."""

import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]


def _source_packages() -> set[str]:
    packages = {"lerobot_objectcentric.configs"}
    for root, prefix in (
        (ROOT / "lerobot_objectcentric", "lerobot_objectcentric"),
        (ROOT / "envs/gym_door", "gym_door"),
    ):
        for init in root.rglob("__init__.py"):
            packages.add(".".join([prefix, *init.parent.relative_to(root).parts]))
    return packages


def test_every_package_is_listed():
    assert set(PYPROJECT["packages"]) == _source_packages()
    assert PYPROJECT["package-dir"]["lerobot_objectcentric.configs"] == "configs"


@pytest.mark.slow
def test_wheel_ships_the_presets(tmp_path):
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            str(ROOT),
            "--no-deps",
            "--no-build-isolation",
            "-q",
            "-w",
            str(tmp_path),
        ],
        check=True,
        capture_output=True,
    )
    (wheel,) = tmp_path.glob("*.whl")
    site = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(site)
    presets = sorted(p.name for p in (ROOT / "configs").glob("*.json"))
    assert (
        presets and sorted(p.name for p in (site / "lerobot_objectcentric/configs").glob("*.json")) == presets
    )
    # Imported from the unpacked wheel (PYTHONPATH comes before the editable install), outside the clone.
    found = subprocess.run(
        [
            sys.executable,
            "-c",
            "from lerobot_objectcentric.benchmark.config import CONFIG_DIR; print(CONFIG_DIR)",
        ],
        check=True,
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env={"PYTHONPATH": str(site), "PATH": "/usr/bin:/bin", "MUJOCO_GL": "egl"},
    ).stdout.split()[-1]
    assert Path(found) == site / "lerobot_objectcentric/configs"


def test_clone_finds_the_top_level_presets():
    from lerobot_objectcentric.benchmark.config import CONFIG_DIR

    assert CONFIG_DIR == ROOT / "configs"
    assert (CONFIG_DIR / "objectcentric_act_cpu.json").is_file()
