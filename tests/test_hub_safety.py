"""`lerobot_objectcentric.hub.safety` without a Hub (the Hub path is exercised in `test_hub_roundtrip.py`)."""

import json

import pytest

from lerobot_objectcentric.hub.safety import (
    UnsafeCheckpointError,
    VerifiedHubLoadMixin,
    check_processor_steps,
)


def _write_pipeline(folder, name: str, steps: list[dict]) -> None:
    (folder / name).write_text(json.dumps({"name": name.removesuffix(".json"), "steps": steps}))


def test_processor_steps_named_by_registry_pass(tmp_path):
    _write_pipeline(
        tmp_path, "policy_preprocessor.json", [{"registry_name": "device_processor", "config": {}}]
    )
    _write_pipeline(tmp_path, "policy_postprocessor.json", [{"registry_name": "unnormalizer_processor"}])
    check_processor_steps(tmp_path)


def test_processor_step_given_by_import_path_is_refused_before_anything_runs(tmp_path):
    touch = {"class": "subprocess.Popen", "config": {"args": ["touch", str(tmp_path / "ran")]}}
    _write_pipeline(tmp_path, "policy_postprocessor.json", [{"registry_name": "device_processor"}, touch])
    with pytest.raises(UnsafeCheckpointError, match=r"policy_postprocessor.json step 1 .*'subprocess.Popen'"):
        check_processor_steps(tmp_path)
    assert not (tmp_path / "ran").exists()


class _Base:
    @classmethod
    def from_pretrained(cls, pretrained_name_or_path, **kwargs):
        return ("base", pretrained_name_or_path, kwargs)


class _Policy(VerifiedHubLoadMixin, _Base):
    pass


def test_local_folders_and_offline_loads_are_left_to_lerobot(tmp_path):
    assert _Policy.from_pretrained(tmp_path) == ("base", tmp_path, {})
    assert _Policy.from_pretrained("user/oc", local_files_only=True) == (
        "base",
        "user/oc",
        {"local_files_only": True},
    )
