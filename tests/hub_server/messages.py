"""Request and response objects passed between the HTTP layer (`server.py`) and the routes."""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

from .store import HubStoreError


@dataclass
class Request:
    method: str
    segments: list[str]  # URL path split on "/" and unquoted one by one (so "%2F" stays inside a name)
    query: dict[str, str]
    headers: Mapping[str, str]
    body: bytes
    base_url: str
    request_log: Callable[[], list[str]]

    def json(self) -> dict:
        try:
            return json.loads(self.body or b"{}")
        except json.JSONDecodeError as error:
            raise HubStoreError(400, f"Request body is not JSON: {error}") from error

    def flag(self, name: str) -> bool:
        return self.query.get(name, "").lower() in ("1", "true")


@dataclass
class Response:
    status: int
    body: bytes = b""
    headers: dict[str, str] = field(default_factory=dict)
    content_length: int = -1

    def __post_init__(self) -> None:
        if self.content_length < 0:
            self.content_length = len(self.body)

    @classmethod
    def json(cls, payload: object, status: int = 200) -> Response:
        return cls(status, json.dumps(payload).encode(), {"Content-Type": "application/json"})

    @classmethod
    def error(cls, status: int, message: str, error_code: str | None = None) -> Response:
        response = cls.json({"error": message}, status)
        response.headers["X-Error-Message"] = message.encode("ascii", "replace").decode()
        if error_code:
            response.headers["X-Error-Code"] = error_code
        return response
