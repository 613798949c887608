"""A loopback server that speaks the OpenAI chat-completions protocol, for offline tests.

It answers LM_att prompts with a scripted gate and LM_pref prompts with a scripted μ and
confidence, and can be told to misbehave first (HTTP errors, malformed replies, slow answers,
a body dripped byte by byte, silence, a reset connection, gzip bodies). Every request is
recorded, so a test can count exactly what reached the "network". Nothing it does outlives
the ``with`` block: a silent or dripping answer stops when the server does.

It lists its models at ``GET /v1/models`` (and llama-server's slot count at ``GET /props``), and
can play the reply-format dialect of a real server (:data:`SERVERS`): which ways of asking for a
JSON schema it rejects, and with what status. Asked with a schema, it answers keyed by feature
name, as a grammar-constrained server does.
"""

from __future__ import annotations

import gzip
import json
import socket
import struct
import threading
import time
import zlib
from collections import deque
from dataclasses import dataclass, field
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any

CHAT = "/v1/chat/completions"
TRANSCRIPTIONS = "/v1/audio/transcriptions"
MODELS = "/v1/models"
PROPS = "/props"

#: How real servers answer each way of asking for a schema-shaped reply (the dialect names are
#: qlap's: ``json_schema``, ``json_object+schema``, ``json_object``, ``none``), and what their
#: ``GET /v1/models`` says in ``owned_by``; from their documentation and, for
#: llama-cpp-python 0.3.36, from a real server.
SERVERS: dict[str, dict[str, Any]] = {
    "openai": {"owned_by": "openai", "rejects": {"json_object+schema": 400}},
    "llama-cpp-python": {"owned_by": "me", "rejects": {"json_schema": 500}},
    "llama-server": {"owned_by": "llamacpp", "rejects": {}},
    "vllm": {"owned_by": "vllm", "rejects": {}},
    "ollama": {"owned_by": "library", "rejects": {}},
    "lm-studio": {
        "owned_by": "organization_owner",
        "rejects": {"json_object+schema": 400, "json_object": 400},
    },
    "plain-json": {"owned_by": "fake", "rejects": {"json_schema": 422, "json_object+schema": 400}},
}


@dataclass(frozen=True)
class Fault:
    """What the server does instead of a correct answer, for one request.

    ``status``: answer with that HTTP error (``retry_after`` sets the header, ``{key}`` in
    ``message`` is replaced by the bearer token received, as real servers do); ``content``: a
    well-formed completion whose text is this (``{key}`` replaced too: a server that echoes the
    key); ``body``: these raw bytes as the HTTP body; ``delay``: sleep this long first (then
    answer correctly unless another field says otherwise). ``drip``: send the answer one byte
    every ``drip`` seconds; ``silent``: read the request and never answer; ``reset``: read the
    request and reset the connection; ``gzip``: compress the answer (``Content-Encoding:
    gzip``); ``headers``: extra response headers.
    """

    status: int | None = None
    retry_after: float | str | None = None
    message: str = "fake error"
    content: str | None = None
    body: bytes | None = None
    delay: float = 0.0
    drip: float | None = None
    silent: bool = False
    reset: bool = False
    gzip: bool = False
    headers: tuple[tuple[str, str], ...] = ()


def status(code: int, retry_after: float | None = 0, message: str = "fake error") -> Fault:
    return Fault(status=code, retry_after=retry_after, message=message)


def content(text: str) -> Fault:
    return Fault(content=text)


def slow(seconds: float) -> Fault:
    return Fault(delay=seconds)


def gzip_bomb(expanded: int) -> bytes:
    """A gzip body of zeros that expands to ``expanded`` bytes (about 1000 times its size)."""
    out = gzip.compress(b"", mtime=0)[:10]  # the gzip header alone
    packer = zlib.compressobj(9, zlib.DEFLATED, -15)
    chunk = bytes(1 << 20)
    parts = [out]
    for _ in range(expanded // len(chunk)):
        parts.append(packer.compress(chunk))
    parts.append(packer.flush())
    return b"".join(parts)  # no trailer: the reader gives up long before it would need one


@dataclass
class Recorded:
    path: str
    headers: dict[str, str]
    body: Any
    raw: bytes = field(repr=False, default=b"")


class FakeOpenAI:
    """``with FakeOpenAI() as server:`` serves on ``server.url`` (``http://127.0.0.1:PORT/v1``).

    ``delay`` is added to every request (for concurrency benchmarks); ``faults`` queued with
    :meth:`push` are used one per request before falling back to the scripted answer.
    """

    def __init__(
        self,
        gate: list[float] | dict[str, float] | None = None,
        mu: list[float] | dict[str, float] | None = None,
        confidence: list[float] | dict[str, float] | None = None,
        transcript: str = "Steer clear of the cone.",
        delay: float = 0.0,
        models: list[str] | None = None,
        owned_by: str = "fake",
        rejects: dict[str, int] | None = None,
        slots: int | None = None,
        models_status: int | None = None,
    ) -> None:
        """``models``: the ids ``GET /v1/models`` lists (default ``["llama3"]``); ``rejects``:
        dialect → HTTP status for the reply formats this server refuses; ``slots``: llama-server's
        ``total_slots`` at ``GET /props`` (none: 404); ``models_status``: answer ``GET /v1/models``
        with this HTTP error instead."""
        self.gate = gate
        self.mu = mu
        self.confidence = confidence
        self.transcript = transcript
        self.delay = delay
        self.models = ["llama3"] if models is None else models
        self.owned_by = owned_by
        self.rejects = dict(rejects or {})
        self.slots = slots
        self.models_status = models_status
        self.requests: list[Recorded] = []
        self.max_in_flight = 0  # most requests being answered at the same moment
        self.busy_s = 0.0  # summed time spent answering: what a serial client would wait
        self._in_flight = 0
        self._faults: deque[Fault] = deque()
        self.always: Fault | None = None  # used for every request once the queue is empty
        self._lock = threading.Lock()
        self._stopped = threading.Event()
        self._httpd: ThreadingHTTPServer | None = None

    # -- control -----------------------------------------------------------------------
    def answer(self, *, gate=None, mu=None, confidence=None) -> None:
        """Set the scripted interpretation (lists in feature order, or dicts by name)."""
        self.gate, self.mu, self.confidence = gate, mu, confidence

    def push(self, *faults: Fault) -> None:
        with self._lock:
            self._faults.extend(faults)

    def count(self, path: str = CHAT) -> int:
        with self._lock:
            return sum(1 for r in self.requests if r.path == path)

    @property
    def url(self) -> str:
        assert self._httpd is not None, "start the server first"
        return f"http://127.0.0.1:{self._httpd.server_address[1]}/v1"

    @classmethod
    def like(cls, server: str, **kw: Any) -> FakeOpenAI:
        """A fake that plays ``server`` (a key of :data:`SERVERS`)."""
        return cls(**SERVERS[server], **kw)

    def dialects(self) -> list[str]:
        """The reply-format dialect of every chat request received, in order."""
        with self._lock:
            return [dialect_of(r.body) for r in self.requests if r.path == CHAT and r.body]

    def __enter__(self) -> FakeOpenAI:
        self._stopped.clear()
        self._httpd = ThreadingHTTPServer(("127.0.0.1", self._port), _handler(self))
        self._httpd.daemon_threads = True
        threading.Thread(target=self._httpd.serve_forever, daemon=True).start()
        return self

    def __exit__(self, *exc: object) -> None:
        assert self._httpd is not None
        self._stopped.set()
        self._httpd.shutdown()
        self._httpd.server_close()

    _port = 0

    def restart(self) -> None:
        """Come back on the same port after ``__exit__`` (a server that was down recovers)."""
        assert self._httpd is not None
        self._port = self._httpd.server_address[1]
        self.__enter__()

    # -- behaviour ---------------------------------------------------------------------
    def _next_fault(self) -> Fault | None:
        with self._lock:
            return self._faults.popleft() if self._faults else self.always

    def _record(self, entry: Recorded) -> None:
        with self._lock:
            self.requests.append(entry)

    def _enter(self, change: int, busy: float = 0.0) -> None:
        with self._lock:
            self._in_flight += change
            self.max_in_flight = max(self.max_in_flight, self._in_flight)
            self.busy_s += busy

    def _chat_reply(self, body: dict[str, Any]) -> str:
        system = next((m["content"] for m in body.get("messages", []) if m["role"] == "system"), "")
        if '"mu"' in system:  # LM_pref asks for {"mu": {...}, "confidence": {...}}
            answer = {"mu": self.mu, "confidence": self.confidence}
        else:
            answer = {"gate": self.gate}
        names = _schema_features(body)
        if names:  # a grammar-constrained server can only answer in the schema's shape
            answer = {k: _keyed(v, names) for k, v in answer.items()}
        return json.dumps(answer)

    def _models_reply(self) -> tuple[int, dict[str, Any]]:
        if self.models_status is not None:
            return self.models_status, {"error": {"message": f"fake ({self.models_status})"}}
        data = [
            {"id": m, "object": "model", "created": 0, "owned_by": self.owned_by}
            for m in self.models
        ]
        return 200, {"object": "list", "data": data}


def dialect_of(body: dict[str, Any]) -> str:
    """How a chat request asked for JSON, in qlap's dialect names."""
    fmt = body.get("response_format")
    if not isinstance(fmt, dict):
        return "none"
    if fmt.get("type") == "json_object":
        return "json_object+schema" if "schema" in fmt else "json_object"
    return str(fmt.get("type"))


def _schema_features(body: dict[str, Any]) -> list[str]:
    """The feature names a request's JSON schema requires, in order (none without a schema)."""
    fmt = body.get("response_format")
    if not isinstance(fmt, dict):
        return []
    schema = fmt.get("schema") or (fmt.get("json_schema") or {}).get("schema") or {}
    for key in schema.get("required", []):
        return list(schema["properties"][key]["required"])
    return []


def _keyed(value: Any, names: list[str]) -> Any:
    if isinstance(value, list) and len(value) == len(names):
        return dict(zip(names, value, strict=True))
    return value


def completion(model: str, text: str) -> dict[str, Any]:
    return {
        "id": "chatcmpl-fake",
        "object": "chat.completion",
        "created": int(time.time()),
        "model": model,
        "choices": [
            {
                "index": 0,
                "message": {"role": "assistant", "content": text},
                "finish_reason": "stop",
            }
        ],
        "usage": {"prompt_tokens": 10, "completion_tokens": 10, "total_tokens": 20},
    }


def _handler(server: FakeOpenAI) -> type[BaseHTTPRequestHandler]:
    class Handler(BaseHTTPRequestHandler):
        def log_message(self, *args: object) -> None:  # keep test output clean
            pass

        def handle(self) -> None:
            # A client that timed out hangs up while a slow answer is being written.
            try:
                super().handle()
            except (BrokenPipeError, ConnectionResetError, ValueError, OSError):
                pass

        def finish(self) -> None:
            try:
                super().finish()
            except (BrokenPipeError, ConnectionResetError, ValueError, OSError):
                pass

        def do_GET(self) -> None:
            path = self.path.split("?")[0]
            headers = {k.lower(): v for k, v in self.headers.items()}
            server._record(Recorded(path, headers, None))
            self.fault = Fault()  # scripted faults are for chat requests
            if path == MODELS:
                code, reply = server._models_reply()
                return self._send(code, json.dumps(reply).encode())
            if path == PROPS and server.slots is not None:
                return self._send(200, json.dumps({"total_slots": server.slots}).encode())
            self._send(404, b'{"detail": "Not Found"}')

        def do_POST(self) -> None:
            server._enter(+1)
            started = time.perf_counter()
            try:
                self._answer()
            finally:
                server._enter(-1, time.perf_counter() - started)

        def _answer(self) -> None:
            raw = self.rfile.read(int(self.headers.get("Content-Length", 0)))
            path = self.path.split("?")[0]
            try:
                body = json.loads(raw) if path == CHAT else None
            except json.JSONDecodeError:
                body = None
            headers = {k.lower(): v for k, v in self.headers.items()}
            server._record(Recorded(path, headers, body, raw))
            # A refused reply format is the server's nature, not a scripted fault.
            refused = server.rejects.get(dialect_of(body)) if path == CHAT and body else None
            if refused is not None:
                self.fault = Fault()
                error = {"error": {"message": f"unsupported response_format ({refused})"}}
                return self._send(refused, json.dumps(error).encode())
            fault = server._next_fault() or Fault()
            self.fault = fault
            delay = server.delay + fault.delay
            if delay:
                time.sleep(delay)
            if fault.silent:
                server._stopped.wait(60)
                self.close_connection = True
                return None
            if fault.reset:
                self.connection.setsockopt(
                    socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0)
                )
                self.connection.close()
                return None
            token = headers.get("authorization", "").removeprefix("Bearer ")
            if fault.status is not None:
                extra = {}
                if fault.retry_after is not None:
                    extra["Retry-After"] = str(fault.retry_after)
                text = f"{fault.message.replace('{key}', token)} ({fault.status})"
                error = {"error": {"message": text, "type": "fake"}}
                return self._send(fault.status, json.dumps(error).encode(), extra)
            if fault.body is not None:
                return self._send(200, fault.body)
            if path == TRANSCRIPTIONS:
                return self._send(200, json.dumps({"text": server.transcript}).encode())
            if path != CHAT or body is None:
                return self._send(404, b'{"error": {"message": "not found"}}')
            text = fault.content if fault.content is not None else server._chat_reply(body)
            text = text.replace("{key}", token)
            self._send(200, json.dumps(completion(body.get("model", "fake"), text)).encode())

        def _send(self, code: int, payload: bytes, headers: dict[str, str] | None = None) -> None:
            fault = self.fault
            if fault.gzip:
                payload = gzip.compress(payload)
            self.send_response(code)
            self.send_header("Content-Type", "application/json")
            self.send_header("Content-Length", str(len(payload)))
            if fault.gzip:
                self.send_header("Content-Encoding", "gzip")
            for name, value in [*(headers or {}).items(), *fault.headers]:
                self.send_header(name, value)
            self.end_headers()
            if fault.drip is None:
                self.wfile.write(payload)
                return
            for i in range(len(payload)):
                if server._stopped.wait(fault.drip):
                    return
                self.wfile.write(payload[i : i + 1])
                self.wfile.flush()

    return Handler


def paper_map_delta(dphi, gate, confidence, mu, params: dict[str, float]):
    """Δθ of the paper's MAP rule (Appendix A), written out here independently of qlap's code,
    to check what a run or a parse reports."""
    import numpy as np

    dphi, gate, confidence, mu = (np.asarray(x, dtype=float) for x in (dphi, gate, confidence, mu))
    lam = 1.0 / (params["alpha"] * (gate + params["eps_prior"]))
    var = params["k"] ** 2 * ((1 - confidence) / (params["eps_var"] + confidence)) ** params["p"]
    capped = np.sign(mu) * np.minimum(np.abs(mu), params["cap"] * np.abs(dphi))
    return (var * dphi + capped) / (lam * var + 1)
