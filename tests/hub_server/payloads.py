"""JSON bodies of the test Hub's answers, in the shapes `huggingface_hub` parses.

Each function turns store objects into the dict the Hub returns for one endpoint; the field names are the
Hub's (camelCase where the Hub uses it) because `huggingface_hub` reads them by name
(`ModelInfo(**data)`, `RepoFile(**entry)`, `GitRefs`, ...).
"""

from __future__ import annotations

import hashlib

from .store import Commit, Repo, StoredFile

USER = "test-user"


def repo_url(base: str, repo: Repo) -> str:
    prefix = "" if repo.repo_type == "model" else f"{repo.repo_type}s/"
    return f"{base}/{prefix}{repo.repo_id}"


def whoami() -> dict:
    token = {"displayName": "test-hub", "role": "write"}
    return {"type": "user", "name": USER, "fullname": "Test User", "orgs": [], "auth": {"accessToken": token}}


def repo_info(repo: Repo, commit: Commit, with_blobs: bool) -> dict:
    siblings = []
    for path, stored in sorted(commit.files.items()):
        sibling: dict = {"rfilename": path}
        if with_blobs:
            sibling.update(size=stored.size, blobId=stored.oid)
            if stored.sha256:
                sibling["lfs"] = {
                    "sha256": stored.sha256,
                    "size": stored.size,
                    "pointerSize": stored.pointer_size,
                }
        siblings.append(sibling)
    info = {
        "_id": hashlib.sha1(f"{repo.repo_type}/{repo.repo_id}".encode()).hexdigest()[:24],
        "id": repo.repo_id,
        "author": repo.repo_id.split("/")[0],
        "sha": commit.oid,
        "lastModified": commit.date,
        "createdAt": repo.created_at,
        "private": repo.private,
        "gated": False,
        "disabled": False,
        "downloads": 0,
        "likes": 0,
        "tags": [],
        "siblings": siblings,
    }
    if repo.repo_type == "model":
        info["modelId"] = repo.repo_id
    return info


def refs(repo: Repo, include_prs: bool) -> dict:
    def ref(kind: str, name: str, oid: str) -> dict:
        return {"name": name, "ref": f"refs/{kind}/{name}", "targetCommit": oid}

    answer = {
        "branches": [ref("heads", name, oid) for name, oid in sorted(repo.branches.items())],
        "tags": [ref("tags", name, oid) for name, oid in sorted(repo.tags.items())],
        "converts": [],
    }
    if include_prs:
        answer["pullRequests"] = []
    return answer


def file_entry(path: str, stored: StoredFile, commit: Commit, expand: bool) -> dict:
    entry: dict = {"type": "file", "oid": stored.oid, "size": stored.size, "path": path}
    if stored.sha256:
        entry["lfs"] = {"oid": stored.sha256, "size": stored.size, "pointerSize": stored.pointer_size}
    if expand:
        entry["lastCommit"] = last_commit(commit)
    return entry


def folder_entry(path: str, commit: Commit, expand: bool) -> dict:
    oid = hashlib.sha1(f"tree\0{commit.oid}\0{path}".encode()).hexdigest()
    entry: dict = {"type": "directory", "oid": oid, "size": 0, "path": path}
    if expand:
        entry["lastCommit"] = last_commit(commit)
    return entry


def last_commit(commit: Commit) -> dict:
    # Approximation: the revision's head commit, not the last commit that touched the path.
    return {"id": commit.oid, "title": commit.title, "date": commit.date}


def folders_of(commit: Commit) -> set[str]:
    """Every directory that contains at least one file of the commit."""
    folders = set()
    for path in commit.files:
        parts = path.split("/")[:-1]
        folders.update("/".join(parts[: i + 1]) for i in range(len(parts)))
    return folders


def tree(commit: Commit, folder: str, recursive: bool, expand: bool) -> list[dict] | None:
    """Entries under ``folder`` ("" for the root); ``None`` if no such directory exists."""
    prefix = f"{folder}/" if folder else ""
    folders = folders_of(commit)
    if folder and folder not in folders:
        return None

    def wanted(path: str) -> bool:
        return path.startswith(prefix) and (recursive or "/" not in path[len(prefix) :])

    entries = [folder_entry(path, commit, expand) for path in sorted(folders) if wanted(path)]
    entries += [file_entry(p, f, commit, expand) for p, f in sorted(commit.files.items()) if wanted(p)]
    return entries


def paths_info(commit: Commit, paths: list[str], expand: bool) -> list[dict]:
    folders = folders_of(commit)
    entries = []
    for path in paths:
        path = path.strip("/")
        if path in commit.files:
            entries.append(file_entry(path, commit.files[path], commit, expand))
        elif path in folders:
            entries.append(folder_entry(path, commit, expand))
    return entries


def commit_history(repo: Repo, commit: Commit) -> list[dict]:
    history = []
    current: Commit | None = commit
    while current is not None:
        history.append(
            {
                "id": current.oid,
                "title": current.title,
                "message": current.message,
                "date": current.date,
                "authors": [{"user": USER}],
            }
        )
        current = repo.commits.get(current.parent) if current.parent else None
    return history
