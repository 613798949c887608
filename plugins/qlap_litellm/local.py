"""The ``local`` backend: a model on an OpenAI-compatible server (Ollama, llama.cpp, vLLM, LM
Studio), no key needed, and its start-up probe of the server (``GET /models``): every way the
server is not what ``--api-base`` and ``--model`` say is one line before any episode starts."""

from __future__ import annotations

import os
import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

from qlap_cli.api import QlapError
from qlap_litellm import failures
from qlap_litellm.backend import LiteLLMBackend
from qlap_litellm.settings import OLLAMA_API_BASE, check_api_base, check_header_value, redact_url
from qlap_litellm.state import STATE

#: What a server's ``GET /models`` says in ``owned_by``, and which server that is.
_SERVERS = {
    "me": "llama-cpp-python",
    "llamacpp": "llama-server",
    "vllm": "vllm",
    "library": "ollama",
    "ollama": "ollama",
}


@dataclass(frozen=True)
class ServerInfo:
    """What the start-up probe learnt: the server (``None`` if not recognised), the models it
    lists and, where it reports one, how many requests it computes at once."""

    server: str | None
    models: tuple[str, ...]
    slots: int | None = None


class LocalBackend(LiteLLMBackend):
    """A model on an OpenAI-compatible server; no key needed.

    ``model`` comes from ``--model``, the scenario's ``llm.model`` or ``QLAP_LOCAL_MODEL``;
    ``api_base`` from ``--api-base``, ``llm.api_base``, ``QLAP_LOCAL_API_BASE`` or Ollama's
    default. ``QLAP_LOCAL_API_KEY`` is sent if the server wants one.

    Construction probes ``GET {api_base}/models`` (except ``--offline``): an unreachable
    server, a missing ``/v1``, a rejected key or a model the server does not list is one
    line before any episode starts, and the server's slot count (llama-server's ``/props``)
    becomes ``qlap compare``'s default concurrency.
    """

    name: ClassVar[str] = "local"
    default_timeout: ClassVar[float] = 120.0  # local models on a CPU are slow
    # A local server keeps computing a request its client gave up on; one more try, not three.
    timeout_retries: ClassVar[int | None] = 1

    def __init__(
        self,
        *,
        model: str | None = None,
        api_base: str | None = None,
        offline: bool = False,
        **transport: Any,
    ) -> None:
        """``transport``: ``cache_dir``, ``use_cache``, ``timeout``, ``max_retries``, ``backoff``,
        ``max_tokens`` (see :class:`LiteLLMBackend`)."""
        model = model or os.environ.get("QLAP_LOCAL_MODEL")
        if not model:
            raise QlapError(
                "the local backend needs a model name: pass --model NAME (e.g. llama3.2 for "
                "Ollama), set llm.model in the scenario, or set QLAP_LOCAL_MODEL"
            )
        api_base = check_api_base(
            api_base or os.environ.get("QLAP_LOCAL_API_BASE") or OLLAMA_API_BASE
        )
        STATE.litellm(self.name)  # now, not inside the first call: a missing extra fails here
        # "openai/<name>" makes litellm speak the OpenAI protocol to api_base; the OpenAI
        # client insists on some key even when the server ignores it.
        super().__init__(
            model=model if model.startswith("openai/") else f"openai/{model}",
            api_base=api_base,
            api_key=check_header_value(
                os.environ.get("QLAP_LOCAL_API_KEY") or "no-key-needed", "QLAP_LOCAL_API_KEY"
            ),
            offline=offline,
            **transport,
        )
        self.info = ServerInfo(None, ()) if offline else self._probe()

    @property
    def preferred_dialect(self) -> str:
        # llama-cpp-python answers OpenAI's json_schema with HTTP 500; ask its way first.
        if self.info.server == "llama-cpp-python":
            return "json_object+schema"
        return super().preferred_dialect

    def default_concurrency(self) -> int:
        """The server's slot count where it reports one, else 1: a single-slot server queues
        concurrent requests, and their waits then run into the timeout."""
        return self.info.slots or 1

    def describe(self) -> Mapping[str, Any]:
        return {**super().describe(), "server": self.info.server}

    def key_fix(self) -> str:
        return "set QLAP_LOCAL_API_KEY to the key the server expects"

    def model_label(self) -> str:
        return self.model.removeprefix("openai/")  # the name the server knows

    # -- the start-up probe ------------------------------------------------------------
    def _probe(self) -> ServerInfo:
        assert self.api_base is not None
        key = (self.api_base, self.model_label())
        if key not in STATE.probes:
            STATE.probes[key] = self._ask_server()
        return STATE.probes[key]

    def _ask_server(self) -> ServerInfo:
        """``GET /models``, read strictly: every way it can fail is a :class:`QlapError`."""
        where = redact_url(self.api_base)
        head = f"{self.name} backend:"
        status, listing = self._get("/models")
        if status in (401, 403):
            raise QlapError(
                f"{head} {where} rejected the API key (HTTP {status}); {self.key_fix()}"
            )
        models = _model_list(listing) if status == 200 else None
        if models is None and not where.endswith("/v1"):
            v1_status, v1_listing = self._get("/v1/models")
            if v1_status == 200 and _model_list(v1_listing) is not None:
                raise QlapError(
                    f"--api-base {where}: the OpenAI-compatible API is under /v1; "
                    f"pass --api-base {where}/v1"
                )
        if status == 404:
            raise QlapError(
                f"{head} {where} has no OpenAI-compatible API (GET /models: HTTP 404); "
                f"check --api-base (it usually ends in /v1)"
            )
        if status == 503:
            raise QlapError(f"{head} {where} is not ready (HTTP 503, loading a model?); retry soon")
        if models is None:
            got = f"HTTP {status}" if status != 200 else "no model list"
            raise QlapError(
                f"{head} {where} does not answer like an OpenAI-compatible server "
                f"(GET /models: {got}); check --api-base"
            )
        wanted = self.model_label()
        match = next((m for m in models if _names_model(m.get("id"), wanted)), None)
        ids = [str(m.get("id")) for m in models]
        if match is None:
            if not ids:
                raise QlapError(
                    f"{head} {where} serves no model yet; load or pull one "
                    f"(Ollama: ollama pull NAME) and pass its name as --model"
                )
            shown = ", ".join(ids[:8]) + (", …" if len(ids) > 8 else "")
            raise QlapError(
                f"{head} {where} does not serve model '{wanted}' (it serves {shown}); "
                f"pass --model {ids[0]}"
            )
        server = _SERVERS.get(str(match.get("owned_by")))
        return ServerInfo(server, tuple(ids), self._slots() if server == "llama-server" else None)

    def _get(self, path: str, root: bool = False) -> tuple[int, Any]:
        """``GET`` ``path`` under the api base (or its root): HTTP status and JSON body, through
        the guarded client (deadline, bounded reply) the chat requests use."""
        import httpx

        from qlap_litellm import transport

        base = re.sub(r"/v1$", "", self.api_base or "") if root else self.api_base
        where = redact_url(self.api_base)
        try:
            with transport.deadline(self.timeout):
                response = transport.http_client().get(
                    f"{base}{path}",
                    headers={"Authorization": f"Bearer {self._api_key}"},
                    timeout=self.timeout,
                )
        except httpx.TimeoutException:
            raise QlapError(
                f"{self.name} backend: {where} did not answer GET {path} within "
                f"{self.timeout:g} s; is the server stuck? raise --timeout or check --api-base"
            ) from None
        except transport.CrossHostRedirect as err:
            raise QlapError(
                f"{self.name} backend: {where}: GET {path}: {self.scrub(str(err))}; set "
                "--api-base to that server if you mean to use it"
            ) from None
        except httpx.HTTPError as err:
            detail = self.scrub(failures.plain(str(failures.root(err))))[:120] or type(err).__name__
            raise QlapError(
                f"{self.name} backend: cannot reach {where} ({detail}); is the server "
                f"running? check --api-base"
            ) from None
        try:
            body = response.json()
        except ValueError:
            body = None
        return response.status_code, body

    def _slots(self) -> int | None:
        """llama-server's ``total_slots`` (its ``--parallel``), if ``/props`` says."""
        try:
            status, props = self._get("/props", root=True)
        except QlapError:
            return None
        slots = props.get("total_slots") if status == 200 and isinstance(props, dict) else None
        valid = isinstance(slots, int) and not isinstance(slots, bool) and slots > 0
        return slots if valid else None


def _model_list(listing: Any) -> list[dict[str, Any]] | None:
    """The entries of an OpenAI ``{"object": "list", "data": [...]}`` body, else ``None``."""
    data = listing.get("data") if isinstance(listing, dict) else None
    if not isinstance(data, list) or not all(isinstance(m, dict) for m in data):
        return None
    return data


def _names_model(listed: Any, wanted: str) -> bool:
    """Whether the id a server lists is the model asked for: the same name, Ollama's default
    tag (``llama3.2`` is ``llama3.2:latest``), or llama-server's file path (``-m``)."""
    if not isinstance(listed, str):
        return False
    file = listed.replace("\\", "/").rsplit("/", 1)[-1]
    return wanted in (listed, listed.removesuffix(":latest"), file, file.removesuffix(".gguf"))
