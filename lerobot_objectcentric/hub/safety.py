"""Verified loading of policy checkpoints from the Hub: checksums checked, no code named by the repo run.

Two gaps in what LeRobot 0.6.1 and `huggingface_hub` check when a policy is loaded from a Hub id:

- `huggingface_hub` compares a downloaded file's size with the Hub's metadata, not its hash, so a file
  altered on the server or on the way, at the same size, loads silently (altered weights or normaliser
  statistics: another policy).
- `PolicyProcessorPipeline.from_pretrained` resolves a step without a ``registry_name`` by importing the
  ``class`` path the JSON names and calling it with the JSON's ``config``: a `policy_preprocessor.json`
  naming ``subprocess.Popen`` runs a command before the "must inherit from ProcessorStep" check.

`VerifiedHubLoadMixin` closes both for the plugin's policies: `from_pretrained(<hub id>)` downloads the
checkpoint's JSON and safetensors files (configs, weights, both processor pipelines and their state), checks
each against the sha256 (LFS) or git blob id the Hub lists (`HfApi.verify_repo_checksums`), refuses processor
steps that are not resolved by registry name, and only then builds the policy from the verified folder.
`lerobot-eval` loads the policy before its processors, so these are read from the same verified cache.
Checkpoints hold only JSON and safetensors: nothing is unpickled (the test suite checks that).
"""

import json
from pathlib import Path

from huggingface_hub import HfApi, snapshot_download
from huggingface_hub import constants as hub_constants
from huggingface_hub.constants import CONFIG_NAME, SAFETENSORS_SINGLE_FILE

CHECKPOINT_PATTERNS = ["*.json", "*.safetensors"]
REQUIRED_FILES = (CONFIG_NAME, SAFETENSORS_SINGLE_FILE)
PROCESSOR_CONFIG_GLOB = "policy_*processor*.json"


class UnsafeCheckpointError(ValueError):
    """A checkpoint from the Hub differs from the Hub's listing or names code to run: it is not loaded."""


def check_checksums(repo_id: str, snapshot: Path, token: str | bool | None = None) -> None:
    """Compare every file of a downloaded snapshot with the Hub's listing of its commit.

    Raises:
        UnsafeCheckpointError: If a file's checksum differs.
    """
    # The snapshot folder is named after the commit it holds.
    verification = HfApi().verify_repo_checksums(
        repo_id, revision=snapshot.name, local_dir=snapshot, token=token
    )
    if verification.mismatches:
        details = "; ".join(
            f"{m['path']}: {m['algorithm']} {m['actual']} != {m['expected']}" for m in verification.mismatches
        )
        raise UnsafeCheckpointError(
            f"Checksum mismatch in {repo_id}@{snapshot.name}, refusing to load it: {details}. "
            "The downloaded files differ from the Hub's listing (altered on the server or in transit)."
        )


def check_processor_steps(folder: Path) -> None:
    """Require every step of the saved processor pipelines in ``folder`` to name a registered step.

    Raises:
        UnsafeCheckpointError: If a step is given by an import path (``class``) instead of ``registry_name``.
    """
    for path in sorted(folder.glob(PROCESSOR_CONFIG_GLOB)):
        for index, step in enumerate(json.loads(path.read_text()).get("steps", [])):
            if "registry_name" not in step:
                raise UnsafeCheckpointError(
                    f"{path.name} step {index} names the import path {step.get('class')!r} instead of a "
                    "registered processor step (`registry_name`); LeRobot would import and call it. "
                    "Refusing to load the checkpoint."
                )


def download_verified_checkpoint(
    repo_id: str,
    *,
    revision: str | None = None,
    cache_dir: str | Path | None = None,
    token: str | bool | None = None,
    force_download: bool = False,
) -> Path:
    """Download a checkpoint's JSON and safetensors files and check them (see the module docstring).

    Args:
        repo_id: Hub id of the policy, `user/name`.
        revision: Branch, tag or commit; None = the default branch.
        cache_dir, token, force_download: As in `huggingface_hub.snapshot_download`.

    Returns:
        The verified snapshot folder (one commit of the repo, in the cache).

    Raises:
        UnsafeCheckpointError: If a checksum differs or a processor step is not a registered one.
        FileNotFoundError: If `config.json` or `model.safetensors` is not in the repo.
    """
    snapshot = Path(
        snapshot_download(
            repo_id,
            revision=revision,
            cache_dir=cache_dir,
            token=token,
            force_download=force_download,
            allow_patterns=CHECKPOINT_PATTERNS,
        )
    )
    check_checksums(repo_id, snapshot, token)
    check_processor_steps(snapshot)
    missing = [name for name in REQUIRED_FILES if not (snapshot / name).is_file()]
    if missing:
        raise FileNotFoundError(f"{repo_id}@{snapshot.name} is not a policy checkpoint: {missing} not found.")
    return snapshot


class VerifiedHubLoadMixin:
    """Makes a policy's `from_pretrained(<hub id>)` load only verified files (put it before
    `PreTrainedPolicy`). Local folders load as before, and so does offline mode (``HF_HUB_OFFLINE=1`` or
    ``local_files_only=True``), where there is no Hub listing to check against."""

    @classmethod
    def from_pretrained(cls, pretrained_name_or_path: str | Path, **kwargs):
        """`PreTrainedPolicy.from_pretrained`, from a verified snapshot when given a Hub id."""
        if (
            Path(pretrained_name_or_path).is_dir()
            or kwargs.get("local_files_only")
            or hub_constants.HF_HUB_OFFLINE
        ):
            return super().from_pretrained(pretrained_name_or_path, **kwargs)
        snapshot = download_verified_checkpoint(
            str(pretrained_name_or_path),
            revision=kwargs.get("revision"),
            cache_dir=kwargs.get("cache_dir"),
            token=kwargs.get("token"),
            force_download=kwargs.get("force_download", False),
        )
        return super().from_pretrained(snapshot, **kwargs)
