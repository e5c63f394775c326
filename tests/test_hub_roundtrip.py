"""Door datasets and policy checkpoints pushed to and pulled from a Hub, through LeRobot's own CLIs.

Everything talks HTTP to the local test Hub (`tests/hub_server/`, 127.0.0.1) with the unmodified
`huggingface_hub` client: every CLI and client script runs in a subprocess whose environment
(`HubServer.client_env`) points ``HF_ENDPOINT`` there, gives it fresh caches (a pull really downloads) and
refuses every other host. One Hub serves the whole module: the recorded dataset and the trained checkpoints
are shared by the tests that read them.

What is pushed: `lerobot-door-record --push_to_hub=true` (dataset + version tag), `lerobot-edit-dataset
--operation.type=merge --push_to_hub=true`, `lerobot-train --policy.push_to_hub=true` (config, safetensors
weights, both processor pipelines, train config, model card). What is pulled: `LeRobotDataset(repo_id)`,
`lerobot-train --dataset.repo_id`, `lerobot-eval --policy.path=<hub id>`, and LeRobot's `make_policy` /
`make_pre_post_processors` (the code `lerobot-eval` runs) with `pickle`/`torch.load` made to raise.
The merge is an expected failure while LeRobot's merge cannot handle (N, 3) features (`MERGE_BUG`).
"""

from __future__ import annotations

import json
import pickle
import subprocess
import sys
import urllib.request
from collections.abc import Iterator
from pathlib import Path

import pytest
from hub_server.fixtures import HubServer, running_hub_server

from lerobot_objectcentric.hub.model_card import PAPER_TITLE

# One pytest worker runs the whole module, so its module-scoped fixtures (recordings, trainings) run once.
pytestmark = pytest.mark.xdist_group("test_hub_roundtrip")
BIN = Path(sys.executable).parent  # the console scripts of this environment
DATASET_ID = "user/door_v1"
PART2_ID = "user/door_v1_part2"
MERGED_ID = "user/door_v1_merged"
SCENE = ["--observation_height=64", "--observation_width=64"]
ENV_SCENE = ["--env.observation_height=64", "--env.observation_width=64"]
# Tiny networks: two training steps on the CPU in seconds.
POLICY_ARGS = {
    "objectcentric_act": [
        "--policy.chunk_size=10",
        "--policy.n_action_steps=10",
        "--policy.dim_model=32",
        "--policy.n_heads=4",
        "--policy.dim_feedforward=64",
        "--policy.n_encoder_layers=1",
        "--policy.n_vae_encoder_layers=1",
        "--policy.latent_dim=8",
        "--policy.pointnet_widths=[16,32,64,128]",
        "--policy.pointnet_head_widths=[64,32,16]",
        "--policy.dp3_hidden=[16,32,64]",
        "--policy.dp3_out_channels=16",
    ],
    "dp3": [
        "--policy.horizon=8",
        "--policy.n_action_steps=4",
        "--policy.drop_n_last_frames=3",
        "--policy.down_dims=[16,32]",
        "--policy.diffusion_step_embed_dim=16",
        "--policy.encoder_hidden=[16,32]",
        "--policy.encoder_out_channels=16",
        "--policy.state_mlp_dims=[16]",
        "--policy.num_inference_steps=2",
    ],
}
POLICY_TYPES = ("objectcentric_act", "dp3")
# The plugin's own processor steps each policy's pre-processor must carry (registry names).
PLUGIN_STEPS = {
    "objectcentric_act": {"objectcentric_point_cloud"},
    "dp3": {"dp3_point_cloud"},
}
FRAME_KEYS = (
    "observation.state",
    "observation.point_cloud",
    "observation.scene_point_cloud",
    "observation.contact_label",
    "action",
    "episode_seed",
)
CAMERAS = ("observation.images.front", "observation.images.front_depth")
_NO_PROXY = urllib.request.build_opener(urllib.request.ProxyHandler({}))
# LeRobot 0.6.1's `merge_datasets` round-trips data parquet files through pandas, which loses the
# `Array2D` type of (N, 3) features such as the point clouds: open upstream bug, fix proposed in PR #3552.
# The test runs the real merge and expects success as soon as the installed LeRobot has the fix.
MERGE_BUG = "LeRobot merge fails on (N, 3) features: https://github.com/huggingface/lerobot/issues/2445"
MERGE_BUG_SIGNATURE = "Conversion failed for column observation.point_cloud"

# --- client scripts (argument: one JSON object; output: one JSON line) -------------------------------------

DATASET_COMPARE = """
import hashlib, json, sys
from pathlib import Path
import numpy as np
from huggingface_hub import HfApi
from lerobot.datasets.lerobot_dataset import LeRobotDataset
args = json.loads(sys.argv[1])
remote = LeRobotDataset(args["repo_id"])  # this process's HF_LEROBOT_HOME is empty: a download
parts = [LeRobotDataset(repo_id, root=root) for repo_id, root in args["parts"]]
def column(ds, key):
    return np.stack([np.asarray(v) for v in ds.hf_dataset.with_format("numpy")[key]])
frames = {key: float(np.abs(column(remote, key) - np.concatenate([column(p, key) for p in parts])).max())
          for key in args["keys"]}
offsets = np.cumsum([0] + [len(p) for p in parts])
video = {}
for camera in args["cameras"]:
    diffs = []
    for part, offset in zip(parts, offsets):
        for i in (0, len(part) // 2, len(part) - 1):
            a, b = remote[int(offset) + i][camera], part[i][camera]
            assert a.shape == b.shape, (a.shape, b.shape)
            diffs.append(float((a - b).abs().mean()))
    video[camera] = max(diffs)
def digests(root):
    return {p.relative_to(root).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
            for sub in ("data", "meta", "videos") for p in Path(root, sub).rglob("*") if p.is_file()}
print(json.dumps({
    "root": str(remote.root),
    "num_episodes": remote.num_episodes,
    "num_frames": remote.num_frames,
    "part_frames": [p.num_frames for p in parts],
    "frames_max_abs_diff": frames,
    "video_mean_abs_diff": video,
    "same_files": digests(remote.root) == digests(parts[0].root) if len(parts) == 1 else None,
    "tags": [t.name for t in HfApi().list_repo_refs(args["repo_id"], repo_type="dataset").tags],
}))
"""

# Loads checkpoints as `lerobot-eval` does (config, `make_policy`, `make_pre_post_processors`), with every
# way to unpickle made to raise.
LOADER = """
import json, pickle, sys
from pathlib import Path
import torch
import lerobot_objectcentric  # registers the plugin, as the CLIs' plugin discovery does
from lerobot.configs.policies import PreTrainedConfig
from lerobot.policies.factory import make_policy, make_pre_post_processors
from lerobot_objectcentric.env_config import DoorEnv
args = json.loads(sys.argv[1])

def refuse(*_args, **_kwargs):
    raise AssertionError("a checkpoint load tried to unpickle")

def refuse_but_numba(original):
    # numba reads the kernels it compiled (the door frame's face search) from its own cache beside our sources
    # with pickle; nothing a checkpoint or the Hub holds gets there.
    def load(*args, **kwargs):
        if sys._getframe(1).f_globals.get("__name__", "").startswith("numba."):
            return original(*args, **kwargs)
        return refuse()
    return load

pickle.load, pickle.loads = refuse_but_numba(pickle.load), refuse_but_numba(pickle.loads)
pickle.Unpickler = torch.load = refuse

def load(path):
    cfg = PreTrainedConfig.from_pretrained(path)
    cfg.pretrained_path = path
    policy = make_policy(cfg, env_cfg=DoorEnv(observation_height=64, observation_width=64))
    pre, post = make_pre_post_processors(cfg, pretrained_path=path)
    return policy, pre, post
"""

# The Hub checkpoint and the local one, run on the same dataset frames.
POLICY_COMPARE = (
    LOADER
    + """
from lerobot.datasets.lerobot_dataset import LeRobotDataset
loaded = {"hub": load(args["repo_id"]), "local": load(args["local"])}
dataset = LeRobotDataset(args["dataset_id"], root=args["dataset_root"])
frames = [{k: v.unsqueeze(0) if isinstance(v, torch.Tensor) else [v] for k, v in dataset[i].items()
           if k.startswith("observation.") or k == "task"} for i in range(args["steps"])]
actions = {}
for name, (policy, pre, post) in loaded.items():
    policy.reset()
    torch.manual_seed(0)
    actions[name] = torch.cat([post(policy.select_action(pre(dict(frame)))) for frame in frames])
weights = {name: policy.state_dict() for name, (policy, _, _) in loaded.items()}


def same(a, b):
    # Bit-equal, NaN included: a reference buffer that no training batch has set stays NaN.
    return torch.equal(a, b) or (a.is_floating_point() and torch.allclose(a, b, rtol=0, atol=0, equal_nan=True))


print(json.dumps({
    "type": loaded["hub"][0].config.type,
    "class": type(loaded["hub"][0]).__name__,
    "actions_shape": list(actions["hub"].shape),
    "actions_equal": bool(torch.equal(actions["hub"], actions["local"])),
    "weights_equal": weights["hub"].keys() == weights["local"].keys()
                     and all(same(weights["hub"][k], weights["local"][k]) for k in weights["hub"]),
}))
"""
)

PUSH_VARIANTS = """
import json, sys
from pathlib import Path
from huggingface_hub import HfApi
args = json.loads(sys.argv[1])
api = HfApi()
for repo_id, left_out in args["variants"].items():
    api.create_repo(repo_id)
    api.upload_folder(repo_id=repo_id, folder_path=args["folder"], ignore_patterns=left_out)
extras = Path(args["extras"])
api.upload_folder(repo_id="user/oc_intact", folder_path=extras, ignore_patterns="processor/*")
api.upload_folder(repo_id="user/oc_processor_runs_code", folder_path=extras / "processor")
print(json.dumps({"ok": True}))
"""

# Each repo loaded; records the exception (type, message) or "loaded".
LOAD_OUTCOMES = (
    LOADER
    + """
outcomes = {}
for repo_id in args["repos"]:
    try:
        load(repo_id)
        outcomes[repo_id] = ["loaded", ""]
    except Exception as error:
        outcomes[repo_id] = [type(error).__name__, str(error)]
cache = Path(args["hf_home"]) / "hub"
print(json.dumps({
    "outcomes": outcomes,
    "markers": sorted(p.name for p in Path(args["marker_dir"]).glob("*")),
    "cached_suffixes": sorted({p.suffix for p in cache.rglob("snapshots/*/*")}),
}))
"""
)

EVIL_CODE = "from pathlib import Path\nPath({marker!r}).write_text('remote code ran')\n"


class _WritesMarkerOnUnpickle:
    """Pickled into the `model.pkl` of a test repo: unpickling it would write a marker file."""

    def __init__(self, marker: str) -> None:
        self.marker = marker

    def __reduce__(self):
        return (Path.write_text, (Path(self.marker), "unpickled"))


# --- helpers -----------------------------------------------------------------------------------------------


def run_all(
    hub: HubServer, jobs: dict[Path, list[str]], timeout: int = 400, check: bool = True
) -> list[subprocess.CompletedProcess]:
    """Run each ``command`` concurrently as a fresh Hub client (own caches under its ``home``); fail with the
    output of any that fails (unless ``check=False``). Concurrency halves the CLIs' start-up time."""
    processes = []
    for home, command in jobs.items():
        env = {**hub.client_env(home), "MUJOCO_GL": "egl"}
        processes.append(
            subprocess.Popen(
                command, env=env, cwd=home, text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE
            )
        )
    results = []
    for process, command in zip(processes, jobs.values(), strict=True):
        try:
            stdout, stderr = process.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            for other in processes:
                other.kill()
                other.communicate()
            pytest.fail(f"{' '.join(command[:3])} ran over {timeout} s")
        results.append(subprocess.CompletedProcess(command, process.returncode, stdout, stderr))
    for result in results:
        if check and result.returncode != 0:
            pytest.fail(
                f"{' '.join(result.args[:3])} failed (exit {result.returncode}):\n{result.stdout[-3000:]}\n"
                f"{result.stderr[-6000:]}\n--- hub log ---\n{hub.log()[-2000:]}"
            )
    return results


def run(hub: HubServer, home: Path, command: list[str], check: bool = True) -> subprocess.CompletedProcess:
    return run_all(hub, {home: command}, check=check)[0]


def run_script(hub: HubServer, home: Path, script: str, **args: object) -> dict:
    result = run(hub, home, [sys.executable, "-c", script, json.dumps(args, default=str)])
    return json.loads(result.stdout.strip().splitlines()[-1])


def hub_get(hub: HubServer, path: str) -> bytes:
    """GET from the test Hub directly (for assertions on what was pushed)."""
    with _NO_PROXY.open(hub.url + path, timeout=30) as response:
        return response.read()


def repo_files(hub: HubServer, repo_id: str, repo_type: str = "model") -> list[str]:
    tree = json.loads(hub_get(hub, f"/api/{repo_type}s/{repo_id}/tree/main?recursive=1"))
    return sorted(entry["path"] for entry in tree if entry["type"] == "file")


def record_command(repo_id: str, root: Path, seed: int, num_episodes: int) -> list[str]:
    return [
        str(BIN / "lerobot-door-record"),
        f"--repo_id={repo_id}",
        f"--root={root}",
        f"--num_episodes={num_episodes}",
        f"--seed={seed}",
        "--episode_length=60",
        *SCENE,
        "--push_to_hub=true",
    ]


def train_command(policy_type: str, repo_id: str, output_dir: Path) -> list[str]:
    return [
        str(BIN / "lerobot-train"),
        f"--policy.type={policy_type}",
        f"--dataset.repo_id={DATASET_ID}",  # no --dataset.root: pulled from the Hub
        "--policy.device=cpu",
        f"--policy.repo_id={repo_id}",
        "--policy.push_to_hub=true",
        f"--output_dir={output_dir}",
        "--steps=2",
        "--batch_size=2",
        "--save_freq=2",
        "--log_freq=1",
        "--env_eval_freq=0",
        "--num_workers=0",
        "--wandb.enable=false",
        *POLICY_ARGS[policy_type],
    ]


# --- fixtures: one Hub, the recordings and one checkpoint per policy type for the whole module -------------


@pytest.fixture(scope="module")
def hub(tmp_path_factory: pytest.TempPathFactory) -> Iterator[HubServer]:
    with running_hub_server(tmp_path_factory.mktemp("hub")) as server:
        yield server


@pytest.fixture(scope="module")
def recordings(hub: HubServer, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Local roots of `user/door_v1` (2 expert episodes, seeds 0-1) and `user/door_v1_part2` (1 episode,
    seed 100), recorded on two "machines" and pushed by `lerobot-door-record`."""
    homes = [tmp_path_factory.mktemp("recorder"), tmp_path_factory.mktemp("recorder2")]
    roots = {DATASET_ID: homes[0] / "door_v1", PART2_ID: homes[1] / "door_v1_part2"}
    run_all(
        hub,
        {
            homes[0]: record_command(DATASET_ID, roots[DATASET_ID], seed=0, num_episodes=2),
            homes[1]: record_command(PART2_ID, roots[PART2_ID], seed=100, num_episodes=1),
        },
    )
    return roots


@pytest.fixture(scope="module")
def checkpoints(hub: HubServer, recordings, tmp_path_factory) -> dict[str, tuple[str, Path]]:
    """Policy type -> (Hub id, local `pretrained_model` folder) of a 2-step `lerobot-train` run that pulled
    `user/door_v1` from the Hub and pushed its checkpoint."""
    homes = {policy_type: tmp_path_factory.mktemp(f"trainer_{policy_type}") for policy_type in POLICY_TYPES}
    repo_ids = {policy_type: f"user/{policy_type}_door" for policy_type in POLICY_TYPES}
    run_all(hub, {homes[t]: train_command(t, repo_ids[t], homes[t] / "train") for t in POLICY_TYPES})
    return {
        t: (repo_ids[t], homes[t] / "train" / "checkpoints" / "last" / "pretrained_model")
        for t in POLICY_TYPES
    }


# --- datasets ----------------------------------------------------------------------------------------------


def test_recorded_dataset_is_pushed_with_its_tag_and_pulled_back_identical(
    hub: HubServer, recordings: dict[str, Path], tmp_path: Path
) -> None:
    pulled = run_script(
        hub,
        tmp_path,
        DATASET_COMPARE,
        repo_id=DATASET_ID,
        parts=[[DATASET_ID, recordings[DATASET_ID]]],
        keys=FRAME_KEYS,
        cameras=CAMERAS,
    )
    assert pulled["root"].startswith(str(tmp_path / "lerobot"))  # a fresh download, not the recorder's root
    assert "v3.0" in pulled["tags"]
    assert (pulled["num_episodes"], pulled["num_frames"]) == (2, 120)
    assert pulled["frames_max_abs_diff"] == dict.fromkeys(FRAME_KEYS, 0.0)
    assert pulled["video_mean_abs_diff"] == dict.fromkeys(CAMERAS, 0.0)  # the same MP4 bytes, decoded
    assert pulled["same_files"]


def test_dataset_recorded_in_two_parts_is_merged_pushed_and_pulled(
    hub: HubServer, recordings: dict[str, Path], tmp_path: Path
) -> None:
    merge = run(  # in a fresh cache: pulls both parts from the Hub, merges them, pushes the result
        hub,
        tmp_path / "merger",
        [
            str(BIN / "lerobot-edit-dataset"),
            f"--new_repo_id={MERGED_ID}",
            "--operation.type=merge",
            f"--operation.repo_ids=['{DATASET_ID}', '{PART2_ID}']",
            "--push_to_hub=true",
        ],
        check=False,
    )
    if merge.returncode != 0 and MERGE_BUG_SIGNATURE in merge.stderr:
        pytest.xfail(MERGE_BUG)
    assert merge.returncode == 0, merge.stderr[-6000:]
    pulled = run_script(
        hub,
        tmp_path / "puller",
        DATASET_COMPARE,
        repo_id=MERGED_ID,
        parts=[[repo_id, root] for repo_id, root in recordings.items()],
        keys=FRAME_KEYS,
        cameras=CAMERAS,
    )
    assert "v3.0" in pulled["tags"]
    assert pulled["num_episodes"] == 3 and pulled["part_frames"] == [120, 60]
    assert pulled["num_frames"] == 180
    assert pulled["frames_max_abs_diff"] == dict.fromkeys(FRAME_KEYS, 0.0)
    for camera, diff in pulled["video_mean_abs_diff"].items():
        assert diff <= 2 / 255, camera  # merging may re-encode; pixel values are in [0, 1]


# --- policies ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("policy_type", POLICY_TYPES)
def test_train_pushes_config_weights_processors_and_model_card(
    hub: HubServer, checkpoints, policy_type: str
) -> None:
    repo_id, local = checkpoints[policy_type]
    files = repo_files(hub, repo_id)
    expected = {
        "README.md",
        "config.json",
        "model.safetensors",
        "train_config.json",
        "policy_preprocessor.json",
        "policy_postprocessor.json",
    }
    assert expected <= set(files)
    assert {Path(f).suffix for f in files} <= {".json", ".safetensors", ".md", ""}, files
    # Byte-identical to the local checkpoint (the card and train config are written at push time).
    for name in ("config.json", "model.safetensors", "policy_preprocessor.json", "policy_postprocessor.json"):
        assert hub_get(hub, f"/{repo_id}/resolve/main/{name}") == (local / name).read_bytes(), name
    assert json.loads(hub_get(hub, f"/{repo_id}/resolve/main/config.json"))["type"] == policy_type
    steps = json.loads(hub_get(hub, f"/{repo_id}/resolve/main/policy_preprocessor.json"))["steps"]
    registry_names = {step.get("registry_name") for step in steps}
    assert PLUGIN_STEPS[policy_type] <= registry_names
    assert {"normalizer_processor", "device_processor"} <= registry_names  # `lerobot-eval` overrides by name
    for step in steps:  # stateful steps' tensors were pushed too
        if "state_file" in step:
            assert step["state_file"] in files

    card = hub_get(hub, f"/{repo_id}/resolve/main/README.md").decode()
    assert f"`{policy_type}`" in card
    assert PAPER_TITLE in card and "@misc{objectcentric_door_opening" in card
    assert f"https://huggingface.co/datasets/{DATASET_ID}" in card
    assert "No evaluation results" in card


@pytest.mark.parametrize("policy_type", POLICY_TYPES)
def test_lerobot_eval_pulls_the_pushed_policy_and_runs_it(
    hub: HubServer, checkpoints, policy_type: str, tmp_path: Path
) -> None:
    repo_id, _ = checkpoints[policy_type]
    run(
        hub,
        tmp_path,
        [
            str(BIN / "lerobot-eval"),
            f"--policy.path={repo_id}",
            "--policy.device=cpu",
            "--env.type=door",
            "--env.episode_length=12",
            *ENV_SCENE,
            "--eval.n_episodes=1",
            "--eval.batch_size=1",
            f"--output_dir={tmp_path / 'eval'}",
        ],
    )
    info = json.loads((tmp_path / "eval" / "eval_info.json").read_text())
    assert 0.0 <= info["overall"]["pc_success"] <= 100.0
    assert info["overall"]["n_episodes"] == 1
    downloads = [line for line in hub.requests() if line.startswith(f"GET /{repo_id}/resolve/")]
    assert any("model.safetensors" in line for line in downloads)
    assert (tmp_path / "hf" / "hub" / f"models--{repo_id.replace('/', '--')}").is_dir()


@pytest.mark.parametrize("policy_type", POLICY_TYPES)
def test_policy_from_the_hub_acts_exactly_like_the_local_checkpoint(
    hub: HubServer, checkpoints, recordings: dict[str, Path], policy_type: str, tmp_path: Path
) -> None:
    repo_id, local = checkpoints[policy_type]
    result = run_script(
        hub,
        tmp_path,
        POLICY_COMPARE,
        repo_id=repo_id,
        local=local,
        dataset_id=DATASET_ID,
        dataset_root=recordings[DATASET_ID],
        steps=6,
    )
    assert result["type"] == policy_type
    assert result["class"] == {"objectcentric_act": "ObjectCentricACTPolicy", "dp3": "DP3Policy"}[policy_type]
    assert result["actions_shape"] == [6, 10]
    assert result["weights_equal"] and result["actions_equal"]


# --- safety ------------------------------------------------------------------------------------------------


def _flip_tensor_bytes(data: bytes) -> bytes:
    """Same size, valid safetensors header, other weights: the last 64 bytes of tensor data inverted."""
    return data[:-64] + bytes(255 - b for b in data[-64:])


def _make_malicious_files(folder: Path, local: Path, markers: Path) -> None:
    """Files a loader that ran repo code, unpickled or imported a processor step by path would act on."""
    folder.mkdir()
    (folder / "modeling_objectcentric_act.py").write_text(EVIL_CODE.format(marker=str(markers / "py")))
    (folder / "__init__.py").write_text(EVIL_CODE.format(marker=str(markers / "init")))
    for name in ("model.pkl", "pytorch_model.bin"):
        (folder / name).write_bytes(pickle.dumps(_WritesMarkerOnUnpickle(str(markers / name))))
    evil = folder / "processor"
    evil.mkdir()
    pipeline = json.loads((local / "policy_preprocessor.json").read_text())
    touch = {"class": "subprocess.Popen", "config": {"args": ["touch", str(markers / "popen")]}}
    pipeline["steps"].insert(0, touch)
    (evil / "policy_preprocessor.json").write_text(json.dumps(pipeline))


def test_hub_loads_never_run_remote_code_or_unpickle_and_refuse_broken_repos(
    hub: HubServer, checkpoints, tmp_path: Path
) -> None:
    # One policy type: the load path (LeRobot's factory, the plugin's mixin) is the same for both.
    _, local = checkpoints["objectcentric_act"]
    markers, extras = tmp_path / "markers", tmp_path / "extras"
    markers.mkdir()
    _make_malicious_files(extras, local, markers)
    variants = {  # repo id -> file left out of the upload
        "user/oc_intact": None,
        "user/oc_weights_flipped": None,
        "user/oc_weights_reversed": None,
        "user/oc_weights_truncated": None,
        "user/oc_no_config": "config.json",
        "user/oc_no_weights": "model.safetensors",
        "user/oc_no_preprocessor": "policy_preprocessor.json",
        "user/oc_processor_runs_code": None,
    }
    run_script(hub, tmp_path / "pusher", PUSH_VARIANTS, folder=local, variants=variants, extras=extras)
    weights = (local / "model.safetensors").read_bytes()
    hub.tamper_file("user/oc_weights_flipped", "model.safetensors", _flip_tensor_bytes(weights))
    hub.tamper_file("user/oc_weights_reversed", "model.safetensors", weights[::-1])
    hub.tamper_file("user/oc_weights_truncated", "model.safetensors", weights[: len(weights) // 2])

    loader = tmp_path / "loader"
    result = run_script(
        hub, loader, LOAD_OUTCOMES, repos=list(variants), marker_dir=markers, hf_home=loader / "hf"
    )
    outcomes = {repo: tuple(outcome) for repo, outcome in result["outcomes"].items()}
    assert outcomes["user/oc_intact"] == ("loaded", "")  # this repo also holds the `.py`/`.pkl`/`.bin` files
    assert result["markers"] == []
    assert set(result["cached_suffixes"]) <= {".json", ".safetensors"}  # `.py`, `.pkl`, `.bin` never fetched
    for repo in ("user/oc_weights_flipped", "user/oc_weights_reversed"):
        error, message = outcomes[repo]
        assert error == "UnsafeCheckpointError" and "Checksum mismatch" in message, outcomes[repo]
        assert "model.safetensors" in message
    error, message = outcomes["user/oc_weights_truncated"]
    assert "Consistency check failed" in message, outcomes["user/oc_weights_truncated"]
    error, message = outcomes["user/oc_processor_runs_code"]
    assert error == "UnsafeCheckpointError" and "'subprocess.Popen'" in message, (error, message)
    error, message = outcomes["user/oc_no_config"]
    assert error == "FileNotFoundError" and "config.json" in message, (error, message)
    error, message = outcomes["user/oc_no_weights"]
    assert error == "FileNotFoundError" and "model.safetensors" in message, (error, message)
    error, message = outcomes["user/oc_no_preprocessor"]
    # LeRobot's error suggests migrating an old checkpoint, naming the missing file.
    assert error in {"FileNotFoundError", "ProcessorMigrationError"}, (error, message)
    assert "policy_preprocessor.json" in message and "not found" in message
