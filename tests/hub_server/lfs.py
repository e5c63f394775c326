"""Git LFS side of the test Hub: the batch API (``basic`` transfer) and the upload target it points to.

Uploads are single-part ``PUT /_lfs/{sha256}`` requests (no ``chunk_size`` header is ever returned, so
the client never uses multipart uploads); the body's sha256 must match the URL. Downloads do not use LFS:
the client fetches file bytes through ``/resolve``.
"""

from __future__ import annotations

import hashlib
import json

from .messages import Request, Response
from .store import HubStoreError, Store


def batch(store: Store, request: Request) -> Response:
    body = request.json()
    if body.get("operation") != "upload":
        raise HubStoreError(
            400, "Only the LFS 'upload' operation is supported (downloads go through resolve)"
        )
    objects = []
    for item in body.get("objects", []):
        oid, size = item["oid"], int(item["size"])
        answer: dict = {"oid": oid, "size": size, "authenticated": True}
        if oid not in store.lfs_objects:
            answer["actions"] = {
                "upload": {"href": f"{request.base_url}/_lfs/{oid}", "expires_in": 3600},
                "verify": {"href": f"{request.base_url}/_lfs/verify", "expires_in": 3600},
            }
        objects.append(answer)
    return Response(
        200,
        json.dumps({"transfer": "basic", "objects": objects}).encode(),
        {"Content-Type": "application/vnd.git-lfs+json"},
    )


def put(store: Store, request: Request, oid: str) -> Response:
    if request.method != "PUT":
        raise HubStoreError(405, f"Use PUT to upload LFS object {oid}")
    actual = hashlib.sha256(request.body).hexdigest()
    if actual != oid:
        raise HubStoreError(400, f"LFS object sha256 mismatch: URL says {oid}, body hashes to {actual}")
    store.lfs_objects[oid] = request.body
    return Response(200)


def verify(store: Store, request: Request) -> Response:
    body = request.json()
    data = store.lfs_objects.get(body.get("oid", ""))
    if data is None or len(data) != int(body.get("size", -1)):
        raise HubStoreError(404, f"LFS object {body.get('oid')} of size {body.get('size')} is not stored")
    return Response.json({})
