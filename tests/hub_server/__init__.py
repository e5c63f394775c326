"""A local Hugging Face Hub-compatible server for tests (see `server.py` for the endpoints).

- `server.py`: HTTP server and entry point (``python -m hub_server.server``), with the endpoint list;
  `routes.py` (routing), `lfs.py` (LFS batch API and upload target), `payloads.py` (JSON shapes),
  `messages.py` (request/response objects), `store.py` (in-memory repositories and LFS objects).
- `fixtures.py`: the `hub_server` pytest fixture, `running_hub_server`, `HubServer.client_env`.
- `client_site/sitecustomize.py`: keeps client subprocesses' Hub traffic on the local server.

Exercised only by tests; nothing here is imported by the plugin.
"""
