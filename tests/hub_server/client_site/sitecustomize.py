"""Keeps `huggingface_hub` traffic of a test client process on the local test Hub.

Loaded automatically by Python in processes whose ``PYTHONPATH`` starts with this folder (the
environment built by `hub_server.fixtures.HubServer.client_env` does that) and active only when
``HUB_TEST_GUARD=1``. Through `huggingface_hub.set_client_factory` (the client's public hook for
custom HTTP clients) it installs a transport that:

- sends requests for ``huggingface.co`` (and the other Hub hosts) to ``HF_ENDPOINT``: a few client code
  paths use hard-coded URLs, e.g. `RepoCard.validate()` posts to ``https://huggingface.co/api/validate-yaml``,
  which `LeRobotDataset.push_to_hub` and `PreTrainedPolicy.push_model_to_hub` call;
- refuses every other non-loopback host with `httpx.ConnectError`, so nothing reaches the internet.

The client's request logic is untouched; the factory builds the same `httpx.Client` as
`huggingface_hub.utils._http.default_client_factory`, only with this transport.
"""

import contextlib
import os


def _install() -> None:
    from urllib.parse import urlsplit

    import httpx
    from huggingface_hub import constants, set_async_client_factory, set_client_factory
    from huggingface_hub.utils._http import (
        async_hf_request_event_hook,
        async_hf_response_event_hook,
        hf_request_event_hook,
    )

    endpoint = urlsplit(os.environ["HF_ENDPOINT"])
    hub_hosts = {"huggingface.co", "hf.co", *getattr(constants, "HF_URL_HOSTS", ())}
    local_hosts = {"127.0.0.1", "localhost", "::1", endpoint.hostname}

    def redirect(request: httpx.Request) -> httpx.Request:
        host = request.url.host
        if host in local_hosts:
            return request
        if host not in hub_hosts:
            raise httpx.ConnectError(f"test hub guard: refusing to reach {request.url}", request=request)
        url = request.url.copy_with(scheme=endpoint.scheme, host=endpoint.hostname, port=endpoint.port)
        headers = httpx.Headers(request.headers)
        headers["Host"] = endpoint.netloc
        return httpx.Request(
            request.method, url, headers=headers, stream=request.stream, extensions=request.extensions
        )

    class LocalHubTransport(httpx.HTTPTransport):
        def handle_request(self, request: httpx.Request) -> httpx.Response:
            return super().handle_request(redirect(request))

    class AsyncLocalHubTransport(httpx.AsyncHTTPTransport):
        async def handle_async_request(self, request: httpx.Request) -> httpx.Response:
            return await super().handle_async_request(redirect(request))

    set_client_factory(
        lambda: httpx.Client(
            event_hooks={"request": [hf_request_event_hook]},
            follow_redirects=True,
            timeout=None,
            transport=LocalHubTransport(),
        )
    )
    set_async_client_factory(
        lambda: httpx.AsyncClient(
            event_hooks={
                "request": [async_hf_request_event_hook],
                "response": [async_hf_response_event_hook],
            },
            follow_redirects=True,
            timeout=None,
            transport=AsyncLocalHubTransport(),
        )
    )


if os.environ.get("HUB_TEST_GUARD") == "1" and os.environ.get("HF_ENDPOINT"):
    with contextlib.suppress(ImportError):  # a Python without huggingface_hub/httpx has nothing to guard
        _install()
