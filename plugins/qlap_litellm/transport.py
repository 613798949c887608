"""The HTTP client qlap hands litellm: a wall-clock deadline per request and bounded replies.

httpx bounds each socket operation (connect, one read, one write), not a request: a server
that sends one byte a second never trips a 5 s read timeout. Here every socket operation made
while a :func:`deadline` is active gets at most the time left until it, so a request ends by
its deadline however the server drips, stalls or resets. Replies are read under a size limit,
counted on the wire and again after decompression: qlap asks for gzip or deflate only and
decodes them itself under the limit, so a small gzip body that expands to gigabytes stops at the
limit instead of filling memory. httpx decodes nothing (it never sees a Content-Encoding).

One client per process: connections pooled in a parent must not be shared by forked workers.
"""

from __future__ import annotations

import os
import threading
import time
import zlib
from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from typing import Any

import httpcore
import httpx

#: Most bytes a reply may have, on the wire and decompressed. Interpretations are a few hundred
#: bytes of JSON; a megabyte is a broken or hostile server.
MAX_REPLY_BYTES = 1 << 20
# What qlap decodes itself (zlib window bits); anything else is refused.
_ENCODINGS = {"identity": None, "gzip": 31, "x-gzip": 31, "deflate": 15}

# [seconds allowed, monotonic end]: the end is set by the request's first socket operation.
_deadline: ContextVar[list[float | None] | None] = ContextVar("qlap_deadline", default=None)


class ReplyTooLarge(httpx.TransportError):
    """The server sent more than :data:`MAX_REPLY_BYTES`; the rest was not read."""


class UnsupportedEncoding(httpx.TransportError):
    """The server compressed its reply in a way qlap does not decode under a limit."""


class CrossHostRedirect(httpx.TransportError):
    """The server redirected the request to another scheme, host or port: its answer would
    be credited to the configured server, so qlap does not follow it."""


class NotAChatCompletion(httpx.TransportError):
    """A 200 reply to a chat request that is not a chat completion (an empty body, a web
    page, an event stream, bytes that are not UTF-8, content that is not text)."""


def chat_problem(body: bytes) -> str | None:
    """What ``body`` (a 200 reply to ``POST …/chat/completions``) is, if not a completion."""
    import json

    if not body.strip():
        return "an empty body"
    try:
        text = body.decode("utf-8")
    except UnicodeDecodeError as err:
        return f"bytes that are not UTF-8 (0x{body[err.start]:02x} at offset {err.start})"
    head = text.lstrip()[:200].lower()
    if head.startswith(("<!doctype", "<html", "<")):
        return "an HTML page"
    if head.startswith(("data:", "event:", ":")):
        return "a server-sent event stream (qlap asked for one reply)"
    try:
        data = json.loads(text)
    except ValueError:
        return "text that is not JSON"
    choices = data.get("choices") if isinstance(data, dict) else None
    if not isinstance(choices, list) or not choices or not isinstance(choices[0], dict):
        return "JSON without a 'choices' list"
    message = choices[0].get("message")
    content = message.get("content") if isinstance(message, dict) else None
    if content is not None and not isinstance(content, str):
        kind = "a number" if isinstance(content, int | float) else type(content).__name__
        return f"{kind} as the message content, not text"
    return None


def _same_host_redirects_only(response: httpx.Response) -> None:
    """httpx's response hook (it runs before a redirect is followed): a redirect elsewhere
    than the request's own scheme, host and port is :class:`CrossHostRedirect`."""
    if not response.has_redirect_location:
        return
    here = response.request.url
    there = here.join(response.headers["location"])
    if (there.scheme, there.host, there.port) != (here.scheme, here.host, here.port):
        where = there.copy_with(username=None, password=None, query=None)
        raise CrossHostRedirect(
            f"the server redirected the request (HTTP {response.status_code}) to {where}, "
            "another host, which qlap does not follow",
            request=response.request,
        )


@contextmanager
def deadline(seconds: float) -> Iterator[None]:
    """The request sent from this thread inside the block ends within ``seconds`` of its
    connecting (or, on a pooled connection, of its first byte sent): the client library's
    own start-up before that is not the server's time."""
    token = _deadline.set([seconds, None])
    try:
        yield
    finally:
        _deadline.reset(token)


def _left(timeout: float | None, expired: type[Exception]) -> float | None:
    """``timeout`` cut to the time left before the deadline; raise ``expired`` past it."""
    state = _deadline.get()
    if state is None:
        return timeout
    if state[1] is None:
        state[1] = time.monotonic() + state[0]
    left = state[1] - time.monotonic()
    if left <= 0:
        raise expired("the request's deadline passed")
    return left if timeout is None else min(timeout, left)


class _DeadlineStream(httpcore.NetworkStream):
    def __init__(self, stream: httpcore.NetworkStream) -> None:
        self._stream = stream

    def read(self, max_bytes: int, timeout: float | None = None) -> bytes:
        return self._stream.read(max_bytes, _left(timeout, httpcore.ReadTimeout))

    def write(self, buffer: bytes, timeout: float | None = None) -> None:
        self._stream.write(buffer, _left(timeout, httpcore.WriteTimeout))

    def close(self) -> None:
        self._stream.close()

    def start_tls(self, ssl_context, server_hostname=None, timeout=None) -> httpcore.NetworkStream:
        left = _left(timeout, httpcore.ConnectTimeout)
        return _DeadlineStream(self._stream.start_tls(ssl_context, server_hostname, left))

    def get_extra_info(self, info: str) -> Any:
        return self._stream.get_extra_info(info)


class _DeadlineBackend(httpcore.NetworkBackend):
    def __init__(self, backend: httpcore.NetworkBackend) -> None:
        self._backend = backend

    def connect_tcp(self, host, port, timeout=None, local_address=None, socket_options=None):
        left = _left(timeout, httpcore.ConnectTimeout)
        stream = self._backend.connect_tcp(host, port, left, local_address, socket_options)
        return _DeadlineStream(stream)

    def connect_unix_socket(self, path, timeout=None, socket_options=None):
        left = _left(timeout, httpcore.ConnectTimeout)
        return _DeadlineStream(self._backend.connect_unix_socket(path, left, socket_options))

    def sleep(self, seconds: float) -> None:
        self._backend.sleep(seconds)


class _BoundedBody(httpx.SyncByteStream):
    """The raw body, decompressed, stopping at :data:`MAX_REPLY_BYTES` either way."""

    def __init__(self, raw: httpx.SyncByteStream, wbits: int | None) -> None:
        self._raw = raw
        self._decoder = zlib.decompressobj(wbits) if wbits is not None else None

    def __iter__(self) -> Iterator[bytes]:
        wire = out = 0
        for chunk in self._raw:
            wire += len(chunk)
            if wire > MAX_REPLY_BYTES:
                raise ReplyTooLarge(f"more than {MAX_REPLY_BYTES} bytes on the wire")
            if self._decoder is None:
                out += len(chunk)
                yield chunk
                continue
            data = chunk
            while data:
                try:
                    piece = self._decoder.decompress(data, MAX_REPLY_BYTES + 1 - out)
                except zlib.error as err:
                    raise httpx.DecodingError(f"bad compressed reply ({err})") from None
                out += len(piece)
                if out > MAX_REPLY_BYTES:
                    raise ReplyTooLarge(f"more than {MAX_REPLY_BYTES} bytes decompressed")
                yield piece
                data = self._decoder.unconsumed_tail
        if self._decoder is not None:
            rest = self._decoder.flush()
            if out + len(rest) > MAX_REPLY_BYTES:
                raise ReplyTooLarge(f"more than {MAX_REPLY_BYTES} bytes decompressed")
            yield rest

    def close(self) -> None:
        self._raw.close()


class GuardedTransport(httpx.BaseTransport):
    """httpx's own transport with deadline-bound sockets and bounded, self-decoded replies."""

    def __init__(self, proxy: str | None = None) -> None:
        self._inner = httpx.HTTPTransport(proxy=proxy, retries=0)
        pool = getattr(self._inner, "_pool", None)
        if pool is None or not hasattr(pool, "_network_backend"):
            raise RuntimeError("this httpx/httpcore lets qlap set no deadline on its sockets")
        pool._network_backend = _DeadlineBackend(pool._network_backend)

    def handle_request(self, request: httpx.Request) -> httpx.Response:
        request.headers["Accept-Encoding"] = "gzip, deflate"
        response = self._inner.handle_request(request)
        encoding = response.headers.get("content-encoding", "").strip().lower() or "identity"
        declared = response.headers.get("content-length", "")
        if encoding not in _ENCODINGS:
            response.close()
            raise UnsupportedEncoding(f"the reply is encoded as {encoding!r}", request=request)
        if declared.isdigit() and int(declared) > MAX_REPLY_BYTES:
            response.close()
            raise ReplyTooLarge(f"the reply announces {declared} bytes", request=request)
        headers = [
            (k, v)
            for k, v in response.headers.raw
            if k.lower() not in (b"content-encoding", b"content-length")
        ]
        stream = _BoundedBody(response.stream, _ENCODINGS[encoding])
        if not (
            request.method == "POST"
            and request.url.path.endswith("/chat/completions")
            and response.status_code == 200
        ):
            return httpx.Response(
                status_code=response.status_code,
                headers=headers,
                stream=stream,
                extensions=response.extensions,
            )
        # A chat reply is read whole here (it is bounded) and must be a chat completion: what
        # else a server may send with 200 is named, not reported by the SDK as a server error.
        try:
            body = b"".join(stream)
        finally:
            stream.close()
        problem = chat_problem(body)
        if problem is not None:
            raise NotAChatCompletion(f"HTTP 200 with {problem}", request=request)
        return httpx.Response(
            status_code=200, headers=headers, content=body, extensions=response.extensions
        )

    def close(self) -> None:
        self._inner.close()


def _proxies() -> dict[str, str | None]:
    """httpx's reading of HTTP(S)_PROXY / NO_PROXY, which a client given a transport skips."""
    try:
        from httpx._utils import get_environment_proxies
    except ImportError:
        return {}
    return get_environment_proxies()


_clients: dict[int, httpx.Client] = {}
_clients_lock = threading.Lock()


def http_client() -> httpx.Client:
    """This process's guarded client (made on first use, again in a forked child)."""
    pid = os.getpid()
    with _clients_lock:
        client = _clients.get(pid)
        if client is None:
            mounts: dict[str, httpx.BaseTransport | None] = {
                pattern: GuardedTransport(proxy) if proxy else None
                for pattern, proxy in _proxies().items()
            }
            client = httpx.Client(
                transport=GuardedTransport(),
                mounts=mounts,
                follow_redirects=True,  # on the same host only: see _same_host_redirects_only
                event_hooks={"response": [_same_host_redirects_only]},
            )
            _clients.clear()  # a parent's client is not ours to use or close
            _clients[pid] = client
        return client


def _after_fork() -> None:
    global _clients_lock
    _clients_lock = threading.Lock()  # another thread may have held it at the fork


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_after_fork)
