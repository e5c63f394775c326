"""A small Hugging Face Hub-compatible HTTP server for tests (stdlib only, in-memory storage).

It speaks the Hub's real HTTP API, so the unmodified `huggingface_hub` client (and LeRobot's push/pull
code on top of it) runs against it when ``HF_ENDPOINT`` points here. Run it as
``python -m hub_server.server --port 0 --port-file PATH`` with ``tests/`` on ``PYTHONPATH``; the
`hub_server` pytest fixture (`fixtures.py`) does that, and the client environment from
`HubServer.client_env` disables Xet (the server implements the LFS protocol only).

Implemented (``{type}`` is ``model``, ``dataset`` or ``space``; ``{prefix}`` is ``""``, ``datasets/`` or
``spaces/``; ``{repo}`` is ``namespace/name``; revisions are branches, tags or 40-hex commit ids):

- ``GET  /api/whoami-v2``                                 a fixed write-access user, ``test-user``
- ``POST /api/validate-yaml``                             always valid (cards are not checked)
- ``POST /api/repos/create``, ``DELETE /api/repos/delete`` the initial commit holds the Hub's
  default ``.gitattributes``; 409 if the repo exists
- ``GET  /api/{type}s/{repo}[/revision/{rev}]``           repo info with ``sha`` and ``siblings``
  (``?blobs=1`` adds sizes, blob ids and LFS info)
- ``GET  /api/{type}s/{repo}/refs``                       branches, tags (``?include_prs=1``: none)
- ``GET  /api/{type}s/{repo}/tree/{rev}[/{path}]``        ``?recursive``, ``?expand`` (lastCommit)
- ``POST /api/{type}s/{repo}/paths-info/{rev}``           form fields ``paths``, ``expand``
- ``GET  /api/{type}s/{repo}/commits/{rev}``              first-parent history
- ``POST /api/{type}s/{repo}/preupload/{rev}``            upload modes: ``lfs`` when size >=
  ``--lfs-threshold`` bytes, a `.gitattributes` LFS suffix (``.safetensors``, ``.parquet``, ...) or a NUL
  byte in the sample; ``regular`` otherwise; ``oid`` of the file already at that path
- ``POST /api/{type}s/{repo}/commit/{branch}``            NDJSON: header (``parentCommit`` checked, 412),
  ``file`` (base64), ``lfsFile`` (object must be uploaded), ``deletedFile``, ``deletedFolder``
- ``POST/DELETE /api/{type}s/{repo}/branch/{branch}``     create (``startingPoint``) / delete
- ``POST /api/{type}s/{repo}/tag/{rev}``, ``DELETE /api/{type}s/{repo}/tag/{tag}``
- ``POST /{prefix}{repo}.git/info/lfs/objects/batch``     LFS batch API, ``basic`` transfer only
- ``PUT  /_lfs/{sha256}``, ``POST /_lfs/verify``          upload target the batch answer points to
  (sha256 of the body checked; ``Content-Length`` or chunked bodies)
- ``HEAD/GET /{prefix}{repo}/resolve/{rev}/{path}``      ``X-Repo-Commit``, ``ETag``, for LFS files
  ``X-Linked-Etag``/``X-Linked-Size``; ``Range`` requests; answered directly (no redirect to a CDN)
- Errors carry the Hub's ``X-Error-Code`` (``RepoNotFound``, ``RevisionNotFound``, ``EntryNotFound``) and
  ``X-Error-Message`` headers and a JSON ``{"error": ...}`` body, which the client maps to its exceptions.

Test-only endpoints (not part of the Hub): ``GET /_test/health``; ``GET /_test/requests`` (every
``"METHOD path status"`` served so far); ``POST /_test/tamper`` with JSON ``{repo_type, repo_id,
revision, path, content_b64}`` (``content_b64: null`` makes the bytes unavailable) to corrupt a stored
file while every listing keeps its original size and hashes.

Deliberately not implemented: Xet storage (``xet-*-token`` routes answer 501 and no ``X-Xet-*`` header is
ever sent), multipart LFS uploads, pull requests (``create_pr``: 501), authentication and access control
(any token is accepted, private repos are readable), gated repos, discussions, Spaces runtime, model card
validation, pagination (all entries in one page), commit ``CommitOperationCopy`` of LFS files across
repos, super-squash, persistence (everything is lost when the process ends).
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from urllib.parse import parse_qs, unquote, urlsplit

from .routes import Request, Response, route
from .store import HubStoreError, Store

logger = logging.getLogger("hub_server")


class HubHTTPServer(ThreadingHTTPServer):
    daemon_threads = True

    def __init__(self, address: tuple[str, int], store: Store) -> None:
        super().__init__(address, HubRequestHandler)
        self.store = store
        self.request_log: list[str] = []
        self.log_lock = threading.Lock()


class HubRequestHandler(BaseHTTPRequestHandler):
    protocol_version = "HTTP/1.1"  # keep-alive, as httpx expects
    server: HubHTTPServer

    def do_GET(self) -> None:
        self._handle("GET")

    def do_HEAD(self) -> None:
        self._handle("HEAD")

    def do_POST(self) -> None:
        self._handle("POST")

    def do_PUT(self) -> None:
        self._handle("PUT")

    def do_DELETE(self) -> None:
        self._handle("DELETE")

    def _handle(self, method: str) -> None:
        url = urlsplit(self.path)
        request = Request(
            method=method,
            segments=[unquote(segment) for segment in url.path.split("/") if segment],
            query={key: values[-1] for key, values in parse_qs(url.query).items()},
            headers=self.headers,
            body=self._read_body(),
            base_url=f"http://{self.headers.get('Host') or '{}:{}'.format(*self.server.server_address)}",
            request_log=self._request_log_copy,
        )
        try:
            response = route(self.server.store, request)
        except HubStoreError as error:
            response = Response.error(error.status, error.message, error.error_code)
        except Exception as error:  # an unexpected server bug: answer 500 and log the traceback
            logger.exception("internal error on %s %s", method, self.path)
            response = Response.error(500, f"test hub internal error: {error!r}")
        with self.server.log_lock:
            self.server.request_log.append(f"{method} {url.path} {response.status}")
        self._send(method, response)

    def _request_log_copy(self) -> list[str]:
        with self.server.log_lock:
            return list(self.server.request_log)

    def _read_body(self) -> bytes:
        if self.headers.get("Transfer-Encoding", "").lower() == "chunked":
            chunks = []
            while True:
                size = int(self.rfile.readline().split(b";")[0].strip(), 16)
                if size == 0:
                    while self.rfile.readline() not in (b"\r\n", b"\n", b""):
                        pass  # trailers
                    return b"".join(chunks)
                chunks.append(self.rfile.read(size))
                self.rfile.readline()
        length = int(self.headers.get("Content-Length") or 0)
        return self.rfile.read(length) if length else b""

    def _send(self, method: str, response: Response) -> None:
        self.send_response(response.status)
        for name, value in response.headers.items():
            self.send_header(name, value)
        self.send_header("Content-Length", str(response.content_length))
        self.end_headers()
        if method != "HEAD":
            self.wfile.write(response.body)

    def log_message(self, format: str, *args: object) -> None:
        logger.info("%s %s", self.address_string(), format % args)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="Hub-compatible HTTP server for tests.")
    parser.add_argument("--host", default="127.0.0.1")
    parser.add_argument("--port", type=int, default=0, help="0 picks a free port")
    parser.add_argument("--port-file", type=Path, help="write the bound port here once listening")
    parser.add_argument("--lfs-threshold", type=int, default=10 * 1024 * 1024, help="in [bytes]")
    args = parser.parse_args(argv)
    logging.basicConfig(stream=sys.stderr, level=logging.INFO, format="%(asctime)s %(message)s")

    server = HubHTTPServer((args.host, args.port), Store(lfs_threshold=args.lfs_threshold))
    port = server.server_address[1]
    if args.port_file is not None:
        tmp = args.port_file.with_suffix(".tmp")
        tmp.write_text(json.dumps({"port": port}))
        tmp.replace(args.port_file)  # atomic: the reader never sees a partial file
    logger.info("test hub listening on http://%s:%d", args.host, port)
    server.serve_forever()


if __name__ == "__main__":
    main()
