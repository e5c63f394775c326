"""In-memory storage of the test Hub: repositories, commits, branches, tags, file bytes.

The model mirrors what the Hub exposes through its HTTP API, not how it stores data:

- a repository has commits (ids are 40-char sha1 hex, like git's), branches and tags pointing at them;
- a commit holds a full snapshot ``path -> StoredFile``; regular files keep their bytes, LFS files keep
  only their sha256, whose bytes live in the repository-independent LFS store (as on the Hub);
- a regular file's ``oid`` is its git blob sha1; an LFS file's ``oid`` is the git sha1 of its LFS pointer.

Tampering (`Store.tamper`) replaces or removes the bytes served for one path of one commit while every
listing keeps the original metadata (size, oid, sha256): the state of a repository whose storage was
corrupted behind the Hub's back.
"""

from __future__ import annotations

import base64
import hashlib
import itertools
import threading
from dataclasses import dataclass, field
from datetime import UTC, datetime

REPO_TYPES = ("model", "dataset", "space")
DEFAULT_BRANCH = "main"
# The Hub's default `.gitattributes` routes these suffixes to LFS whatever their size.
_LFS_SUFFIX_LIST = (
    ".7z .arrow .bin .bz2 .ckpt .ftz .gz .h5 .joblib .mlmodel .model .msgpack .npy .npz .onnx .ot "
    ".parquet .pb .pickle .pkl .pt .pth .rar .safetensors .tar .tflite .tgz .wasm .xz .zip .zst .mp4 "
    ".avi .mkv .png .jpg .jpeg .webp"
)
LFS_SUFFIXES = tuple(_LFS_SUFFIX_LIST.split())
GITATTRIBUTES = "".join(f"*{suffix} filter=lfs diff=lfs merge=lfs -text\n" for suffix in LFS_SUFFIXES)


class HubStoreError(Exception):
    """A request the Hub would refuse; carries the HTTP status and the Hub's ``X-Error-Code``."""

    def __init__(self, status: int, message: str, error_code: str | None = None) -> None:
        super().__init__(message)
        self.status = status
        self.message = message
        self.error_code = error_code


def git_blob_sha1(data: bytes) -> str:
    """Git object id of a blob with content ``data`` (what the Hub reports as a regular file's oid)."""
    return hashlib.sha1(b"blob %d\0" % len(data) + data).hexdigest()


def lfs_pointer(sha256: str, size: int) -> bytes:
    """Git LFS pointer file committed in place of an LFS file's content."""
    return f"version https://git-lfs.github.com/spec/v1\noid sha256:{sha256}\nsize {size}\n".encode()


def now_iso() -> str:
    """Current UTC time in the Hub's format (``2024-01-02T03:04:05.000Z``)."""
    return datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%S.000Z")


@dataclass(frozen=True)
class StoredFile:
    """One file of a commit's snapshot.

    Attributes:
        size: Size of the file's content in [bytes].
        oid: Git blob sha1 (regular) or git sha1 of the LFS pointer (LFS).
        sha256: Content sha256 for LFS files, ``None`` for regular files.
        content: Bytes of a regular file; ``None`` for LFS files (their bytes are in the LFS store).
    """

    size: int
    oid: str
    sha256: str | None = None
    content: bytes | None = None

    @property
    def pointer_size(self) -> int:
        return len(lfs_pointer(self.sha256, self.size)) if self.sha256 else 0

    @property
    def etag(self) -> str:
        """What the Hub sends as (linked) ETag: the sha256 for LFS files, the blob sha1 otherwise."""
        return self.sha256 or self.oid


@dataclass
class Commit:
    oid: str
    parent: str | None
    title: str
    message: str
    date: str
    files: dict[str, StoredFile]


@dataclass
class Repo:
    repo_type: str
    repo_id: str
    private: bool
    created_at: str
    commits: dict[str, Commit] = field(default_factory=dict)
    branches: dict[str, str] = field(default_factory=dict)
    tags: dict[str, str] = field(default_factory=dict)
    # (commit oid, path) -> bytes served instead of the stored ones; None makes the bytes unavailable.
    tampered: dict[tuple[str, str], bytes | None] = field(default_factory=dict)

    def resolve(self, revision: str) -> Commit:
        """Commit named by a branch, a tag or a full commit id."""
        oid = self.branches.get(revision) or self.tags.get(revision)
        if oid is None and revision in self.commits:
            oid = revision
        if oid is None:
            raise HubStoreError(404, f"Invalid rev id: {revision}", "RevisionNotFound")
        return self.commits[oid]


class Store:
    """Thread-safe registry of repositories plus the shared LFS object store (sha256 -> bytes)."""

    def __init__(self, lfs_threshold: int) -> None:
        self.lfs_threshold = lfs_threshold
        self.lfs_objects: dict[str, bytes] = {}
        self._repos: dict[tuple[str, str], Repo] = {}
        self._lock = threading.RLock()
        self._counter = itertools.count()

    # ── repositories ────────────────────────────────────────────────

    def get_repo(self, repo_type: str, repo_id: str) -> Repo:
        repo = self._repos.get((repo_type, repo_id))
        if repo is None:
            raise HubStoreError(404, f"Repository not found: {repo_type}s/{repo_id}", "RepoNotFound")
        return repo

    def create_repo(self, repo_type: str, repo_id: str, private: bool) -> Repo:
        if repo_type not in REPO_TYPES:
            raise HubStoreError(400, f"Invalid repo type {repo_type!r}, expected one of {REPO_TYPES}")
        with self._lock:
            if (repo_type, repo_id) in self._repos:
                raise HubStoreError(409, f"You already created this {repo_type} repo: {repo_id}")
            repo = Repo(repo_type, repo_id, private, created_at=now_iso())
            attributes = GITATTRIBUTES.encode()
            initial = StoredFile(len(attributes), git_blob_sha1(attributes), content=attributes)
            self._add_commit(repo, None, "initial commit", "", {".gitattributes": initial}, DEFAULT_BRANCH)
            self._repos[(repo_type, repo_id)] = repo
            return repo

    def delete_repo(self, repo_type: str, repo_id: str) -> None:
        with self._lock:
            self.get_repo(repo_type, repo_id)
            del self._repos[(repo_type, repo_id)]

    # ── commits ─────────────────────────────────────────────────────

    def upload_mode(self, path: str, size: int, sample: bytes) -> str:
        """``"lfs"`` or ``"regular"``, decided as the Hub does: size, `.gitattributes` suffixes, binary sample."""
        if size >= self.lfs_threshold or path.lower().endswith(LFS_SUFFIXES) or b"\0" in sample:
            return "lfs"
        return "regular"

    def commit(self, repo: Repo, branch: str, header: dict, operations: list[tuple[str, dict]]) -> Commit:
        """Apply NDJSON commit operations (``file``, ``lfsFile``, ``deletedFile``, ``deletedFolder``)."""
        with self._lock:
            if branch not in repo.branches:
                raise HubStoreError(404, f"Invalid rev id: {branch} is not a branch", "RevisionNotFound")
            head = repo.commits[repo.branches[branch]]
            parent_commit = header.get("parentCommit")
            if parent_commit and parent_commit != head.oid:
                raise HubStoreError(
                    412, f"parentCommit {parent_commit} is not the head of {branch} ({head.oid})"
                )
            files = dict(head.files)
            for key, value in operations:
                self._apply(files, key, value)
            title = header.get("summary") or "Upload files"
            return self._add_commit(repo, head.oid, title, header.get("description", ""), files, branch)

    def _apply(self, files: dict[str, StoredFile], key: str, value: dict) -> None:
        path = value["path"]
        if key == "file":
            content = value["content"]
            data = base64.b64decode(content) if value.get("encoding") == "base64" else content.encode()
            files[path] = StoredFile(len(data), git_blob_sha1(data), content=data)
        elif key == "lfsFile":
            sha256 = value["oid"]
            if sha256 not in self.lfs_objects:
                raise HubStoreError(422, f"LFS object {sha256} for {path!r} was never uploaded")
            size = len(self.lfs_objects[sha256])
            files[path] = StoredFile(size, git_blob_sha1(lfs_pointer(sha256, size)), sha256=sha256)
        elif key == "deletedFile":
            if files.pop(path, None) is None:
                raise HubStoreError(404, f"A file with this name doesn't exist: {path}", "EntryNotFound")
        elif key == "deletedFolder":
            prefix = path.rstrip("/") + "/"
            for name in [name for name in files if name.startswith(prefix)]:
                del files[name]
        else:
            raise HubStoreError(400, f"Unsupported commit operation {key!r}")

    def _add_commit(
        self,
        repo: Repo,
        parent: str | None,
        title: str,
        message: str,
        files: dict[str, StoredFile],
        branch: str,
    ) -> Commit:
        tree = "".join(f"{path}\0{f.oid}\n" for path, f in sorted(files.items()))
        seed = f"{repo.repo_type}/{repo.repo_id}\n{parent}\n{title}\n{next(self._counter)}\n{tree}"
        commit = Commit(hashlib.sha1(seed.encode()).hexdigest(), parent, title, message, now_iso(), files)
        repo.commits[commit.oid] = commit
        repo.branches[branch] = commit.oid
        return commit

    # ── refs ────────────────────────────────────────────────────────

    def create_branch(self, repo: Repo, branch: str, starting_point: str | None) -> None:
        with self._lock:
            if branch in repo.branches:
                raise HubStoreError(409, f"Reference already exists: refs/heads/{branch}")
            repo.branches[branch] = repo.resolve(starting_point or DEFAULT_BRANCH).oid

    def delete_branch(self, repo: Repo, branch: str) -> None:
        with self._lock:
            if repo.branches.pop(branch, None) is None:
                raise HubStoreError(404, f"Invalid rev id: {branch}", "RevisionNotFound")

    def create_tag(self, repo: Repo, tag: str, revision: str) -> None:
        with self._lock:
            if tag in repo.tags:
                raise HubStoreError(409, f"Tag already exists: {tag}")
            repo.tags[tag] = repo.resolve(revision).oid

    def delete_tag(self, repo: Repo, tag: str) -> None:
        with self._lock:
            if repo.tags.pop(tag, None) is None:
                raise HubStoreError(404, f"Invalid rev id: {tag}", "RevisionNotFound")

    # ── file bytes ──────────────────────────────────────────────────

    def read(self, repo: Repo, commit: Commit, path: str) -> bytes:
        """Bytes served for ``path`` at ``commit`` (tampered bytes if a test replaced them)."""
        stored = commit.files.get(path)
        if stored is None:
            raise HubStoreError(404, f"Entry not found: {path}", "EntryNotFound")
        key = (commit.oid, path)
        data = repo.tampered[key] if key in repo.tampered else self._stored_bytes(stored)
        if data is None:
            raise HubStoreError(
                404, f"The content of {path} is not available at {commit.oid}", "EntryNotFound"
            )
        return data

    def _stored_bytes(self, stored: StoredFile) -> bytes:
        return stored.content if stored.sha256 is None else self.lfs_objects[stored.sha256]

    def tamper(self, repo: Repo, revision: str, path: str, data: bytes | None) -> None:
        """Serve ``data`` (or nothing, if None) for ``path`` at ``revision``; metadata stays unchanged."""
        with self._lock:
            commit = repo.resolve(revision)
            if path not in commit.files:
                raise HubStoreError(404, f"Entry not found: {path}", "EntryNotFound")
            repo.tampered[(commit.oid, path)] = data
