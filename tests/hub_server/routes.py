"""Routing of the test Hub: maps a request's path segments to the store (endpoints: see `server.py`)."""

from __future__ import annotations

import base64
import json
from collections.abc import Callable
from urllib.parse import parse_qs

from . import lfs, payloads
from .messages import Request, Response
from .store import REPO_TYPES, HubStoreError, Repo, Store

XET_UNSUPPORTED = "Xet storage is not supported by the test hub: set HF_HUB_DISABLE_XET=1 in the client."


def route(store: Store, request: Request) -> Response:
    segments, method = request.segments, request.method
    if segments[:1] == ["api"]:
        return _route_api(store, request, segments[1:])
    if segments[:1] == ["_lfs"] and len(segments) == 2:
        return lfs.verify(store, request) if segments[1] == "verify" else lfs.put(store, request, segments[1])
    if segments[:1] == ["_test"]:
        return _route_test(store, request, segments[1:])
    repo_type = {"datasets": "dataset", "spaces": "space"}.get(segments[0] if segments else "", "model")
    rest = segments if repo_type == "model" else segments[1:]
    if len(rest) >= 5 and rest[2] == "resolve" and method in ("GET", "HEAD"):
        repo = store.get_repo(repo_type, "/".join(rest[:2]))
        return _resolve(store, request, repo, rest[3], "/".join(rest[4:]))
    if len(rest) == 6 and rest[1].endswith(".git") and rest[2:] == ["info", "lfs", "objects", "batch"]:
        store.get_repo(repo_type, f"{rest[0]}/{rest[1][: -len('.git')]}")
        return lfs.batch(store, request)
    raise HubStoreError(404, f"No route for {method} /{'/'.join(segments)}")


def _route_api(store: Store, request: Request, segments: list[str]) -> Response:
    method = request.method
    if segments == ["whoami-v2"]:
        return Response.json(payloads.whoami())
    if segments == ["validate-yaml"]:
        return Response.json({"errors": [], "warnings": []})
    if segments[:1] == ["repos"]:
        return _route_repos(store, request, segments[1:])
    repo_type = segments[0][:-1] if segments and segments[0].endswith("s") else ""
    if repo_type not in REPO_TYPES or len(segments) < 3:
        raise HubStoreError(404, f"No route for {method} /api/{'/'.join(segments)}")
    repo = store.get_repo(repo_type, "/".join(segments[1:3]))
    action, args = (segments[3], segments[4:]) if len(segments) > 3 else ("", [])
    if any(action.startswith(name) for name in ("xet-read-token", "xet-write-token")):
        return Response.error(501, XET_UNSUPPORTED)
    handler = _REPO_ROUTES.get((method, action))
    if handler is None or (action and not args and action not in ("refs",)):
        raise HubStoreError(404, f"No route for {method} /api/{'/'.join(segments)}")
    return handler(store, request, repo, args)


def _route_repos(store: Store, request: Request, segments: list[str]) -> Response:
    body = request.json()
    repo_type = body.get("type") or "model"
    repo_id = f"{body.get('organization') or payloads.USER}/{body['name']}"
    if segments == ["create"] and request.method == "POST":
        private = body.get("private") or body.get("visibility") == "private"
        try:
            repo = store.create_repo(repo_type, repo_id, bool(private))
        except HubStoreError as error:
            if error.status != 409:
                raise
            existing = store.get_repo(repo_type, repo_id)
            return Response.json(
                {"error": error.message, "url": payloads.repo_url(request.base_url, existing)}, 409
            )
        url = payloads.repo_url(request.base_url, repo)
        return Response.json({"url": url, "name": repo_id, "id": repo_id})
    if segments == ["delete"] and request.method == "DELETE":
        store.delete_repo(repo_type, repo_id)
        return Response.json({})
    raise HubStoreError(404, f"No route for {request.method} /api/repos/{'/'.join(segments)}")


def _info(store: Store, request: Request, repo: Repo, args: list[str]) -> Response:
    commit = repo.resolve(args[0] if args else "main")
    return Response.json(payloads.repo_info(repo, commit, with_blobs=request.flag("blobs")))


def _refs(store: Store, request: Request, repo: Repo, args: list[str]) -> Response:
    return Response.json(payloads.refs(repo, include_prs=request.flag("include_prs")))


def _tree(store: Store, request: Request, repo: Repo, args: list[str]) -> Response:
    commit, folder = repo.resolve(args[0]), "/".join(args[1:]).strip("/")
    entries = payloads.tree(
        commit, folder, recursive=request.flag("recursive"), expand=request.flag("expand")
    )
    if entries is None:
        raise HubStoreError(404, f"Entry not found: {folder}", "EntryNotFound")
    return Response.json(entries)


def _paths_info(store: Store, request: Request, repo: Repo, args: list[str]) -> Response:
    form = parse_qs(request.body.decode())
    if request.headers.get("Content-Type", "").startswith("application/json"):
        form = {
            key: value if isinstance(value, list) else [str(value)] for key, value in request.json().items()
        }
    expand = form.get("expand", ["False"])[-1].lower() in ("1", "true")
    return Response.json(payloads.paths_info(repo.resolve(args[0]), form.get("paths", []), expand))


def _commits(store: Store, request: Request, repo: Repo, args: list[str]) -> Response:
    return Response.json(payloads.commit_history(repo, repo.resolve(args[0])))


def _preupload(store: Store, request: Request, repo: Repo, args: list[str]) -> Response:
    commit = repo.resolve(args[0])
    files = []
    for item in request.json().get("files", []):
        path, sample = item["path"], base64.b64decode(item.get("sample", ""))
        existing = commit.files.get(path)
        files.append(
            {
                "path": path,
                "uploadMode": store.upload_mode(path, int(item["size"]), sample),
                "shouldIgnore": False,
                "oid": existing.etag if existing else None,
            }
        )
    return Response.json({"files": files, "commitOid": commit.oid})


def _commit(store: Store, request: Request, repo: Repo, args: list[str]) -> Response:
    if request.flag("create_pr"):
        return Response.error(501, "Pull requests are not supported by the test hub.")
    lines = [json.loads(line) for line in request.body.splitlines() if line.strip()]
    if not lines or lines[0].get("key") != "header":
        raise HubStoreError(400, "A commit payload must start with a 'header' line")
    operations = [(line["key"], line["value"]) for line in lines[1:]]
    commit = store.commit(repo, args[0], lines[0]["value"], operations)
    url = f"{payloads.repo_url(request.base_url, repo)}/commit/{commit.oid}"
    return Response.json({"success": True, "commitOid": commit.oid, "commitUrl": url, "pullRequestUrl": None})


def _create_branch(store: Store, request: Request, repo: Repo, args: list[str]) -> Response:
    store.create_branch(repo, args[0], request.json().get("startingPoint"))
    return Response.json({})


def _delete_branch(store: Store, request: Request, repo: Repo, args: list[str]) -> Response:
    store.delete_branch(repo, args[0])
    return Response.json({})


def _create_tag(store: Store, request: Request, repo: Repo, args: list[str]) -> Response:
    store.create_tag(repo, request.json()["tag"], args[0])
    return Response.json({})


def _delete_tag(store: Store, request: Request, repo: Repo, args: list[str]) -> Response:
    store.delete_tag(repo, args[0])
    return Response.json({})


_REPO_ROUTES: dict[tuple[str, str], Callable[[Store, Request, Repo, list[str]], Response]] = {
    ("GET", ""): _info,
    ("GET", "revision"): _info,
    ("GET", "refs"): _refs,
    ("GET", "tree"): _tree,
    ("POST", "paths-info"): _paths_info,
    ("GET", "commits"): _commits,
    ("POST", "preupload"): _preupload,
    ("POST", "commit"): _commit,
    ("POST", "branch"): _create_branch,
    ("DELETE", "branch"): _delete_branch,
    ("POST", "tag"): _create_tag,
    ("DELETE", "tag"): _delete_tag,
}


def _resolve(store: Store, request: Request, repo: Repo, revision: str, path: str) -> Response:
    commit = repo.resolve(revision)
    data = store.read(repo, commit, path)
    stored = commit.files[path]
    headers = {
        "Content-Type": "application/octet-stream",
        "Accept-Ranges": "bytes",
        "ETag": f'"{stored.etag}"',
        "X-Repo-Commit": commit.oid,
    }
    if stored.sha256:
        headers.update({"X-Linked-Etag": f'"{stored.sha256}"', "X-Linked-Size": str(stored.size)})
    byte_range = request.headers.get("Range", "")
    if byte_range.startswith("bytes=") and data:
        start_text, _, end_text = byte_range[len("bytes=") :].split(",")[0].partition("-")
        start = int(start_text) if start_text else max(len(data) - int(end_text), 0)
        end = min(int(end_text), len(data) - 1) if end_text and start_text else len(data) - 1
        if start >= len(data):
            return Response(416, headers={"Content-Range": f"bytes */{len(data)}"})
        headers["Content-Range"] = f"bytes {start}-{end}/{len(data)}"
        return Response(206, data[start : end + 1], headers)
    return Response(200, data, headers)


def _route_test(store: Store, request: Request, segments: list[str]) -> Response:
    if segments == ["health"]:
        return Response.json({"ok": True})
    if segments == ["requests"]:
        return Response.json(request.request_log())
    if segments == ["tamper"] and request.method == "POST":
        body = request.json()
        repo = store.get_repo(body.get("repo_type") or "model", body["repo_id"])
        content = body.get("content_b64")
        data = None if content is None else base64.b64decode(content)
        store.tamper(repo, body.get("revision") or "main", body["path"], data)
        return Response.json({})
    raise HubStoreError(404, f"No route for {request.method} /_test/{'/'.join(segments)}")
