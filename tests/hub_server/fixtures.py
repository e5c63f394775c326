"""Pytest fixture and helpers that run the test Hub (`server.py`) in a subprocess.

Register with ``pytest_plugins = ["hub_server.fixtures"]`` (``tests/`` on ``sys.path``, as pytest's
default rootdir/conftest handling arranges). Typical use::

    def test_push_then_pull(hub_server, tmp_path):
        env = hub_server.client_env(tmp_path / "pusher")
        subprocess.run([sys.executable, "-c", PUSH_SCRIPT], env=env, check=True)

`huggingface_hub` and LeRobot read ``HF_ENDPOINT``/``HF_HOME``/``HF_LEROBOT_HOME`` at import time, so
the client side runs in subprocesses started with `HubServer.client_env`, each with its own caches.
"""

from __future__ import annotations

import base64
import contextlib
import json
import os
import subprocess
import sys
import time
import urllib.error
import urllib.request
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

TESTS_DIR = Path(__file__).resolve().parent.parent
CLIENT_SITE_DIR = Path(__file__).resolve().parent / "client_site"
DUMMY_TOKEN = "hf_testhubdummytoken0000000000000000"
_NO_PROXY_OPENER = urllib.request.build_opener(urllib.request.ProxyHandler({}))


@dataclass
class HubServer:
    """Handle on a running test Hub.

    Attributes:
        url: Base URL, ``http://127.0.0.1:<port>``: the client's ``HF_ENDPOINT``.
        process: The server subprocess.
        log_path: File receiving the server's stdout and stderr (one line per request).
    """

    url: str
    process: subprocess.Popen
    log_path: Path

    def client_env(self, home: Path) -> dict[str, str]:
        """Environment for a client subprocess: this Hub, fresh caches under ``home``, no Xet, no internet.

        Every inherited ``HF_*``/``HUGGINGFACE_*`` variable is dropped first (an ``HF_HUB_OFFLINE=1`` or a
        shared cache from the caller must not leak in). ``PYTHONPATH`` gains `client_site/`, whose
        `sitecustomize` reroutes hard-coded ``huggingface.co`` URLs to this Hub and refuses other hosts.
        """
        env = {
            k: v for k, v in os.environ.items() if not k.startswith(("HF_", "HUGGINGFACE_", "LEROBOT_HOME"))
        }
        (home / "hf").mkdir(parents=True, exist_ok=True)
        (home / "lerobot").mkdir(parents=True, exist_ok=True)
        env.update(
            HF_ENDPOINT=self.url,
            HF_HOME=str(home / "hf"),
            HF_LEROBOT_HOME=str(home / "lerobot"),
            HF_TOKEN=DUMMY_TOKEN,
            HF_HUB_OFFLINE="0",
            HF_HUB_DISABLE_XET="1",
            HF_HUB_ENABLE_HF_TRANSFER="0",
            HF_HUB_DISABLE_TELEMETRY="1",
            HF_HUB_DISABLE_UPDATE_CHECK="1",
            HF_HUB_DISABLE_PROGRESS_BARS="1",
            HUB_TEST_GUARD="1",
            NO_PROXY="127.0.0.1,localhost",
            no_proxy="127.0.0.1,localhost",
            PYTHONPATH=os.pathsep.join(p for p in (str(CLIENT_SITE_DIR), env.get("PYTHONPATH")) if p),
        )
        return env

    def tamper_file(
        self, repo_id: str, path: str, data: bytes | None, *, repo_type: str = "model", revision: str = "main"
    ) -> None:
        """Serve ``data`` for ``path`` at ``revision`` (``None``: answer 404) while every listing (tree,
        paths-info, siblings) and the ``ETag``/``X-Linked-Size`` headers keep the original metadata."""
        content = None if data is None else base64.b64encode(data).decode()
        self._call(
            "POST",
            "/_test/tamper",
            {
                "repo_type": repo_type,
                "repo_id": repo_id,
                "revision": revision,
                "path": path,
                "content_b64": content,
            },
        )

    def requests(self) -> list[str]:
        """Every request served so far, as ``"METHOD /path status"``."""
        return self._call("GET", "/_test/requests")

    def log(self) -> str:
        return self.log_path.read_text(errors="replace") if self.log_path.exists() else ""

    def _call(self, method: str, path: str, payload: dict | None = None) -> object:
        body = None if payload is None else json.dumps(payload).encode()
        request = urllib.request.Request(self.url + path, data=body, method=method)
        request.add_header("Content-Type", "application/json")
        try:
            with _NO_PROXY_OPENER.open(request, timeout=10) as response:
                return json.loads(response.read() or b"null")
        except urllib.error.HTTPError as error:
            detail = error.read().decode(errors="replace")
            raise RuntimeError(f"test hub answered {error.code} to {method} {path}: {detail}") from error


def start_hub_server(
    workdir: Path, *, lfs_threshold: int = 10 * 1024 * 1024, timeout_s: float = 30.0
) -> HubServer:
    """Start the server on a free 127.0.0.1 port and wait until it answers.

    Raises:
        RuntimeError: If it exits or does not answer within ``timeout_s`` [s]; the message holds its log.
    """
    workdir.mkdir(parents=True, exist_ok=True)
    port_file, log_path = workdir / "port.json", workdir / "server.log"
    port_file.unlink(missing_ok=True)
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join(p for p in (str(TESTS_DIR), os.environ.get("PYTHONPATH")) if p),
    }
    command = [
        sys.executable,
        "-m",
        "hub_server.server",
        "--port",
        "0",
        "--port-file",
        str(port_file),
        "--lfs-threshold",
        str(lfs_threshold),
    ]
    with log_path.open("wb") as log:
        process = subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT, env=env, cwd=workdir)
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if process.poll() is not None:
            break
        if port_file.exists():
            server = HubServer(
                f"http://127.0.0.1:{json.loads(port_file.read_text())['port']}", process, log_path
            )
            with contextlib.suppress(OSError):
                server._call("GET", "/_test/health")
                return server
        time.sleep(0.05)
    stop_hub_server(process)
    log_text = log_path.read_text(errors="replace")
    state = f"exited with code {process.returncode}" if process.returncode is not None else "did not answer"
    raise RuntimeError(f"test hub server {state} within {timeout_s} s; its log:\n{log_text}")


def stop_hub_server(process: subprocess.Popen) -> None:
    """Terminate the server, kill it if it lingers, and reap it (no process is left behind)."""
    if process.poll() is None:
        process.terminate()
        try:
            process.wait(timeout=5)
        except subprocess.TimeoutExpired:
            process.kill()
    process.wait()


@contextlib.contextmanager
def running_hub_server(workdir: Path, *, lfs_threshold: int = 10 * 1024 * 1024) -> Iterator[HubServer]:
    """Context manager form of `start_hub_server`, for a server with non-default settings."""
    server = start_hub_server(workdir, lfs_threshold=lfs_threshold)
    try:
        yield server
    finally:
        stop_hub_server(server.process)


@pytest.fixture
def hub_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[HubServer]:
    """A fresh, empty test Hub for one test (default LFS threshold: 10 MiB)."""
    with running_hub_server(tmp_path_factory.mktemp("hub_server")) as server:
        yield server
