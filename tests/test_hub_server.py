"""The test Hub (`tests/hub_server/`) against the genuine `huggingface_hub` client and LeRobot's own code.

Client code runs in subprocesses with `HubServer.client_env` (the client reads ``HF_ENDPOINT`` and its
cache locations at import time); each script prints one JSON line that the test checks.
"""

from __future__ import annotations

import hashlib
import json
import socket
import subprocess
import sys
from pathlib import Path

import pytest
from hub_server import fixtures
from hub_server.fixtures import HubServer, running_hub_server, start_hub_server

hub_server = fixtures.hub_server  # the fixture, also when tests/conftest.py does not register the plugin

LFS_THRESHOLD = 1000  # [bytes]: small enough that a 2 kB text file goes through LFS

PUSH_SCRIPT = """
import json, sys
from huggingface_hub import HfApi
args = json.loads(sys.argv[1])
api = HfApi()
url = api.create_repo(args["repo_id"])
api.upload_folder(repo_id=args["repo_id"], folder_path=args["folder"], commit_message="add files")
api.create_tag(args["repo_id"], tag="v1.0")
api.create_branch(args["repo_id"], branch="dev")
api.upload_file(path_or_fileobj=args["dev_file"], path_in_repo="notes.txt", repo_id=args["repo_id"],
                revision="dev")
refs = api.list_repo_refs(args["repo_id"])
print(json.dumps({
    "url": url, "repo_id": url.repo_id,
    "branches": {b.name: b.target_commit for b in refs.branches},
    "tags": {t.name: t.target_commit for t in refs.tags},
    "main_sha": api.repo_info(args["repo_id"]).sha,
    "dev_files": sorted(api.list_repo_files(args["repo_id"], revision="dev")),
    "lfs": {f.path: f.lfs is not None for f in api.list_repo_tree(args["repo_id"], recursive=True)
            if hasattr(f, "lfs")},
}))
"""

PULL_SCRIPT = """
import hashlib, json, os, sys
from pathlib import Path
from huggingface_hub import HfApi, hf_hub_download, snapshot_download
from huggingface_hub.errors import EntryNotFoundError, RepositoryNotFoundError, RevisionNotFoundError
args = json.loads(sys.argv[1])
repo_id, cache = args["repo_id"], Path(args["cache"])
def digests(folder):
    return {p.relative_to(folder).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in Path(folder).rglob("*") if p.is_file()}
def error_of(call):
    try:
        call()
    except (EntryNotFoundError, RevisionNotFoundError, RepositoryNotFoundError) as error:
        return type(error).__name__
    return None
one = hf_hub_download(repo_id, "sub/weights.safetensors", revision="v1.0", cache_dir=cache / "file")
print(json.dumps({
    "file_by_tag": hashlib.sha256(Path(one).read_bytes()).hexdigest(),
    "snapshot_by_tag": digests(snapshot_download(repo_id, revision="v1.0", cache_dir=cache / "tag")),
    "snapshot_by_branch": digests(snapshot_download(repo_id, revision="dev", cache_dir=cache / "dev")),
    "info_sha": HfApi().repo_info(repo_id, revision="v1.0").sha,
    "missing_file": error_of(lambda: hf_hub_download(repo_id, "nope.txt", cache_dir=cache / "x")),
    "missing_revision": error_of(lambda: hf_hub_download(repo_id, "small.txt", revision="v9",
                                                         cache_dir=cache / "x")),
    "missing_repo": error_of(lambda: HfApi().repo_info("user/none")),
}))
"""

DOWNLOAD_SCRIPT = """
import hashlib, json, sys
from pathlib import Path
from huggingface_hub import hf_hub_download
args = json.loads(sys.argv[1])
try:
    path = hf_hub_download(args["repo_id"], args["filename"])
    print(json.dumps({"sha256": hashlib.sha256(Path(path).read_bytes()).hexdigest()}))
except Exception as error:
    print(json.dumps({"error": type(error).__name__, "message": str(error)}))
"""

FRAMES_OF = """
def frames_of(dataset):
    keys = ("observation.state", "action", "episode_index", "frame_index")
    return [{key: dataset[i][key].tolist() for key in keys} | {"task": dataset[i]["task"]}
            for i in range(len(dataset))]
"""

GUARD_SCRIPT = """
import json
from huggingface_hub import ModelCard, get_session
ModelCard("---\\nlicense: mit\\n---\\nA card.").validate()  # posts to a hard-coded huggingface.co URL
try:
    get_session().get("https://example.com/")
    outcome = "reached"
except Exception as error:
    outcome = str(error)
print(json.dumps({"outcome": outcome}))
"""

DATASET_PUSH_SCRIPT = (
    """
import json, sys
import numpy as np
from lerobot.datasets.lerobot_dataset import LeRobotDataset
args = json.loads(sys.argv[1])
"""
    + FRAMES_OF
    + """
features = {
    "observation.state": {"dtype": "float32", "shape": (3,), "names": ["x", "y", "z"]},
    "action": {"dtype": "float32", "shape": (2,), "names": ["a", "b"]},
}
dataset = LeRobotDataset.create(args["repo_id"], fps=10, features=features, root=args["root"], use_videos=False)
rng = np.random.default_rng(0)
for episode_length in (4, 6):
    for _ in range(episode_length):
        dataset.add_frame({"observation.state": rng.standard_normal(3).astype(np.float32),
                           "action": rng.standard_normal(2).astype(np.float32), "task": "open the door"})
    dataset.save_episode()
dataset.finalize()
dataset.push_to_hub()
local = LeRobotDataset(args["repo_id"], root=args["root"])
print(json.dumps({"num_frames": dataset.num_frames, "frames": frames_of(local)}))
"""
)

DATASET_PULL_SCRIPT = (
    """
import json, sys
from huggingface_hub import HfApi
from lerobot.datasets.lerobot_dataset import LeRobotDataset
args = json.loads(sys.argv[1])
"""
    + FRAMES_OF
    + """
dataset = LeRobotDataset(args["repo_id"])
tags = [t.name for t in HfApi().list_repo_refs(args["repo_id"], repo_type="dataset").tags]
print(json.dumps({"frames": frames_of(dataset), "num_episodes": dataset.num_episodes, "tags": tags,
                  "root": str(dataset.root)}))
"""
)


def run_client(hub: HubServer, home: Path, script: str, **args: object) -> dict:
    """Run ``script`` in a fresh client process (own caches under ``home``) and parse its JSON line."""
    result = subprocess.run(
        [sys.executable, "-c", script, json.dumps(args, default=str)],
        env=hub.client_env(home),
        capture_output=True,
        text=True,
        timeout=120,
    )
    if result.returncode != 0:
        pytest.fail(f"client failed:\n{result.stderr[-6000:]}\n--- server log ---\n{hub.log()[-3000:]}")
    return json.loads(result.stdout.strip().splitlines()[-1])


def sha256_files(folder: Path) -> dict[str, str]:
    return {
        p.relative_to(folder).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in folder.rglob("*")
        if p.is_file()
    }


def make_source_folder(folder: Path) -> None:
    (folder / "sub").mkdir(parents=True)
    (folder / "small.txt").write_bytes(b"s" * 130)  # 121-149 bytes: the size that crashes olah
    (folder / "large.txt").write_bytes(b"0123456789" * 200)  # over LFS_THRESHOLD: LFS
    (folder / "sub" / "weights.safetensors").write_bytes(bytes(range(256)) * 2)  # LFS by suffix
    (folder / "config.json").write_text('{"a": 1}')


def test_server_start_failure_raises_with_its_log(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(fixtures, "TESTS_DIR", tmp_path / "nowhere")  # the server module cannot be found
    with pytest.raises(RuntimeError, match=r"exited with code 1(.|\n)*No module named 'hub_server'"):
        start_hub_server(tmp_path / "server")


def test_server_stops_and_leaves_no_process(tmp_path: Path) -> None:
    with running_hub_server(tmp_path) as hub:
        process, port = hub.process, int(hub.url.rsplit(":", 1)[1])
        assert hub.requests() == ["GET /_test/health 200"]
    assert process.returncode is not None
    with pytest.raises(OSError), socket.create_connection(("127.0.0.1", port), timeout=1):
        pass


def test_client_push_tags_branches_and_pulls_identical_bytes(tmp_path: Path) -> None:
    source = tmp_path / "source"
    make_source_folder(source)
    (tmp_path / "notes.txt").write_text("dev only")
    with running_hub_server(tmp_path / "server", lfs_threshold=LFS_THRESHOLD) as hub:
        pushed = run_client(
            hub,
            tmp_path / "pusher",
            PUSH_SCRIPT,
            repo_id="user/repo",
            folder=source,
            dev_file=tmp_path / "notes.txt",
        )
        pulled = run_client(hub, tmp_path / "puller", PULL_SCRIPT, repo_id="user/repo", cache=tmp_path / "c")
        served = hub.requests()

    assert pushed["url"] == f"{hub.url}/user/repo" and pushed["repo_id"] == "user/repo"
    assert pushed["tags"] == {"v1.0": pushed["main_sha"]}
    assert set(pushed["branches"]) == {"main", "dev"} and pushed["branches"]["dev"] != pushed["main_sha"]
    assert pushed["dev_files"] == sorted([".gitattributes", "notes.txt", *sha256_files(source)])
    assert pushed["lfs"] == {
        ".gitattributes": False,
        "config.json": False,
        "small.txt": False,
        "large.txt": True,
        "sub/weights.safetensors": True,
    }
    expected = sha256_files(source)
    tag_snapshot = {k: v for k, v in pulled["snapshot_by_tag"].items() if k != ".gitattributes"}
    assert tag_snapshot == expected
    assert pulled["file_by_tag"] == expected["sub/weights.safetensors"]
    dev_snapshot = pulled["snapshot_by_branch"]
    assert dev_snapshot["notes.txt"] == hashlib.sha256(b"dev only").hexdigest()
    assert {k: dev_snapshot[k] for k in expected} == expected
    assert pulled["info_sha"] == pushed["main_sha"]
    assert (pulled["missing_file"], pulled["missing_revision"], pulled["missing_repo"]) == (
        "RemoteEntryNotFoundError",
        "RevisionNotFoundError",
        "RepositoryNotFoundError",
    )
    assert sum(line.startswith("PUT /_lfs/") for line in served) == 2
    assert not any("xet" in line for line in served)


def test_tampered_or_missing_bytes_are_served_as_set(tmp_path: Path) -> None:
    source = tmp_path / "source"
    make_source_folder(source)
    with running_hub_server(tmp_path / "server", lfs_threshold=LFS_THRESHOLD) as hub:
        run_client(
            hub,
            tmp_path / "pusher",
            PUSH_SCRIPT,
            repo_id="user/repo",
            folder=source,
            dev_file=source / "config.json",
        )
        original = (source / "sub" / "weights.safetensors").read_bytes()
        same_size = bytes(reversed(original))
        hub.tamper_file("user/repo", "sub/weights.safetensors", same_size)
        hub.tamper_file("user/repo", "large.txt", b"short")
        hub.tamper_file("user/repo", "config.json", None)
        results = {
            name: run_client(
                hub, tmp_path / name.replace("/", "_"), DOWNLOAD_SCRIPT, repo_id="user/repo", filename=name
            )
            for name in ("sub/weights.safetensors", "large.txt", "config.json")
        }
    assert results["sub/weights.safetensors"] == {"sha256": hashlib.sha256(same_size).hexdigest()}
    assert "Consistency check failed" in results["large.txt"]["message"]
    assert results["config.json"]["error"] == "RemoteEntryNotFoundError"


def test_client_guard_reroutes_hub_urls_and_refuses_other_hosts(
    hub_server: HubServer, tmp_path: Path
) -> None:
    result = run_client(hub_server, tmp_path / "client", GUARD_SCRIPT)
    assert "test hub guard: refusing to reach https://example.com/" in result["outcome"]
    assert "POST /api/validate-yaml 200" in hub_server.requests()


def test_lerobot_dataset_push_to_hub_then_load_in_fresh_cache(hub_server: HubServer, tmp_path: Path) -> None:
    repo_id = "user/door_roundtrip"
    pushed = run_client(
        hub_server, tmp_path / "pusher", DATASET_PUSH_SCRIPT, repo_id=repo_id, root=tmp_path / "local_dataset"
    )
    remote = run_client(hub_server, tmp_path / "puller", DATASET_PULL_SCRIPT, repo_id=repo_id)

    assert pushed["num_frames"] == 10 and remote["num_episodes"] == 2
    assert remote["frames"] == pushed["frames"]
    assert [f["frame_index"] for f in remote["frames"]] == [*range(4), *range(6)]
    assert "v3.0" in remote["tags"]
    assert remote["root"].startswith(str(tmp_path / "puller" / "lerobot"))
