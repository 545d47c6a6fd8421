"""navharness-serve: any registered backbone behind an OpenAI-compatible HTTP API on 127.0.0.1.

    navharness-serve --backbone heuristic --port 8000
    navharness backbone=vllm backbone.model=hosted_vllm/heuristic backbone.api_base=http://127.0.0.1:8000/v1

Endpoints: ``POST /v1/chat/completions`` (non-streaming) and ``GET /v1/models``.

The reply's ``usage`` is counted like a provider would, not taken from the backbone
(see navharness/tokens.py for the tokenizer, the image formula and the prefix-cache rule):
prompt_tokens over the serialized prompt, images by OpenAI's tile formula,
``prompt_tokens_details.cached_tokens`` from a simulated OpenAI prefix cache, completion_tokens
over the reply text and tool calls. ``max_tokens`` / ``max_completion_tokens`` cut the reply
(finish_reason "length"). The response's ``model`` is the requested name (so a client pricing
``openai/gpt-4o`` against this server gets gpt-4o prices); any model name is accepted.

For load and fault tests: ``--latency-ms`` adds a delay to every request; ``--fault-rate``
draws a fault per request from 429 (with Retry-After), 500, timeout (holds the request for
``--fault-timeout-s``, then 504), malformed JSON body and truncated reply (finish_reason
"length", text cut in half); ``--fault-sequence 429,500,ok`` makes the first requests follow a
fixed schedule (also ``empty``: a 200 with usage but no choices). Faults are drawn in arrival
order from ``--seed``.

In-process use (tests, benchmarks)::

    async with serve_in_background(backbone_name="heuristic", latency_ms=50) as server:
        server.url        # http://127.0.0.1:PORT/v1
        server.stats      # requests, faults by kind
"""

from __future__ import annotations

import argparse
import asyncio
import json
import random
import signal
import sys
import time
import uuid
from collections import Counter, deque
from contextlib import asynccontextmanager
from dataclasses import dataclass, field
from typing import Any, AsyncIterator, Iterable

from aiohttp import web

from navharness import tokens
from navharness.backbone import Backbone, BackboneError

FAULTS = ("429", "500", "timeout", "malformed", "truncated")  # the random mix
SCHEDULE_KINDS = FAULTS + ("ok", "empty")  # also allowed in --fault-sequence
HOST = "127.0.0.1"


class FaultPlan:
    """Which fault (or "ok") the next request gets: the fixed schedule first, then random draws."""

    def __init__(self, rate: float = 0.0, sequence: Iterable[str] = (), seed: int = 0):
        sequence = [s.strip() for s in sequence if s.strip()]
        bad = [s for s in sequence if s not in SCHEDULE_KINDS]
        if bad:
            raise ValueError(f"unknown fault {bad[0]!r}; faults are {', '.join(SCHEDULE_KINDS)}")
        if not 0.0 <= rate <= 1.0:
            raise ValueError("fault rate must be in [0, 1]")
        self.rate = rate
        self.sequence = deque(sequence)
        self.rng = random.Random(seed)

    def next(self) -> str:
        if self.sequence:
            return self.sequence.popleft()
        if self.rate and self.rng.random() < self.rate:
            return self.rng.choice(FAULTS)
        return "ok"


@dataclass
class Stats:
    requests: int = 0
    faults: Counter = field(default_factory=Counter)
    in_flight: int = 0
    max_in_flight: int = 0


def _error(status: int, message: str, kind: str, headers: dict[str, str] | None = None) -> web.Response:
    return web.json_response({"error": {"message": message, "type": kind, "code": status}}, status=status, headers=headers)


class ChatServer:
    def __init__(
        self,
        backbone: Backbone,
        *,
        model_name: str,
        latency_ms: float = 0.0,
        faults: FaultPlan | None = None,
        fault_timeout_s: float = 30.0,
        retry_after_s: float = 1.0,
        prefix_cache_blocks: int = 200_000,
    ):
        self.backbone = backbone
        self.model_name = model_name
        self.latency_s = latency_ms / 1000.0
        self.faults = faults or FaultPlan()
        self.fault_timeout_s = fault_timeout_s
        self.retry_after_s = retry_after_s
        self.prefix = tokens.PrefixCache(prefix_cache_blocks)
        self.stats = Stats()
        self.started = int(time.time())

    def app(self) -> web.Application:
        app = web.Application(client_max_size=256 * 1024 * 1024)  # prompts with many base64 frames
        app.router.add_get("/v1/models", self.models)
        app.router.add_post("/v1/chat/completions", self.chat)
        return app

    async def models(self, request: web.Request) -> web.Response:
        model = {"id": self.model_name, "object": "model", "created": self.started, "owned_by": "navharness"}
        return web.json_response({"object": "list", "data": [model]})

    async def chat(self, request: web.Request) -> web.Response:
        self.stats.requests += 1
        self.stats.in_flight += 1
        self.stats.max_in_flight = max(self.stats.max_in_flight, self.stats.in_flight)
        try:
            return await self._chat(request)
        finally:
            self.stats.in_flight -= 1

    async def _chat(self, request: web.Request) -> web.Response:
        try:
            raw = await request.read()
            # Parsing megabytes of base64 frames takes tens of ms: not on the event loop.
            body = await asyncio.to_thread(json.loads, raw) if len(raw) > 262144 else json.loads(raw)
        except (json.JSONDecodeError, UnicodeDecodeError):
            return _error(400, "request body is not JSON", "invalid_request_error")
        messages = body.get("messages") if isinstance(body, dict) else None
        if not isinstance(messages, list) or not messages:
            return _error(400, "'messages' must be a non-empty list", "invalid_request_error")
        if body.get("stream"):
            return _error(400, "stream=true is not supported by navharness-serve", "invalid_request_error")
        fault = self.faults.next()  # drawn on arrival, so a schedule follows request order
        if fault != "ok":
            self.stats.faults[fault] += 1
        if self.latency_s:
            await asyncio.sleep(self.latency_s)

        if fault == "429":
            headers = {"Retry-After": f"{self.retry_after_s:g}"}
            return _error(429, "rate limit reached (injected)", "rate_limit_error", headers)
        if fault == "500":
            return _error(500, "internal server error (injected)", "server_error")
        if fault == "timeout":
            await asyncio.sleep(self.fault_timeout_s)  # longer than the client waits, but bounded
            return _error(504, "gateway timeout (injected)", "server_error")
        if fault == "malformed":
            return web.Response(text='{"id": "chatcmpl-broken", "object": "chat.comp', content_type="application/json")

        tools = body.get("tools") or None
        # Tokenizing a long prompt takes milliseconds: keep it off the event loop.
        prompt = await asyncio.to_thread(tokens.prompt_tokens, messages, tools)
        hashes = await asyncio.to_thread(tokens.block_hashes, prompt.ids)
        try:
            completion = await self.backbone.complete(
                messages, tools=tools, temperature=body.get("temperature"), seed=body.get("seed")
            )
        except BackboneError as err:
            return _error(500, f"backbone failed: {err}", "server_error")
        cached = self.prefix.lookup_and_store(hashes)

        text, tool_calls = completion.text or "", list(completion.tool_calls or [])
        out_ids = tokens.encode(text)
        finish = "tool_calls" if tool_calls else "stop"
        limit = body.get("max_completion_tokens") or body.get("max_tokens")
        if fault == "truncated" or (isinstance(limit, int) and 0 < limit < len(out_ids)):
            keep = len(out_ids) // 2 if fault == "truncated" else limit
            out_ids, tool_calls, finish = out_ids[:keep], [], "length"
            text = tokens.encoding().decode(out_ids)
        for i, call in enumerate(tool_calls):
            call.setdefault("id", f"call_{i}")
            call.setdefault("type", "function")
        out_tokens = len(out_ids) + (tokens.count_text(json.dumps(tool_calls)) if tool_calls else 0)

        usage = {
            "prompt_tokens": prompt.count,
            "completion_tokens": out_tokens,
            "total_tokens": prompt.count + out_tokens,
            "prompt_tokens_details": {"cached_tokens": cached, "image_tokens": prompt.image_tokens},
            "completion_tokens_details": {"reasoning_tokens": 0},
        }
        if fault == "empty":  # a 200 that bills the prompt but carries no answer
            usage.update(completion_tokens=0, total_tokens=prompt.count)
            choices = []
        else:
            message: dict[str, Any] = {"role": "assistant", "content": text}
            if tool_calls:
                message["tool_calls"] = tool_calls
            choices = [{"index": 0, "message": message, "finish_reason": finish}]
        return web.json_response(
            {
                "id": f"chatcmpl-{uuid.uuid4().hex[:24]}",
                "object": "chat.completion",
                "created": int(time.time()),
                "model": body.get("model") or self.model_name,
                "choices": choices,
                "usage": usage,
            }
        )


@dataclass
class ServerHandle:
    url: str  # base URL for OpenAI clients: http://127.0.0.1:PORT/v1
    port: int
    server: ChatServer
    runner: web.AppRunner

    @property
    def stats(self) -> Stats:
        return self.server.stats

    def __str__(self) -> str:
        return self.url

    async def close(self) -> None:
        await self.runner.cleanup()
        await self.server.backbone.aclose()


def build_backbone(name: str, options: dict[str, Any] | None = None) -> Backbone:
    from navharness import registry

    return registry.build("backbone", {"name": name, **(options or {})})


async def start_server(
    backbone_name: str = "heuristic",
    *,
    backbone: Backbone | None = None,
    backbone_options: dict[str, Any] | None = None,
    host: str = HOST,
    port: int = 0,
    latency_ms: float = 0.0,
    fault_rate: float = 0.0,
    fault_sequence: Iterable[str] = (),
    fault_timeout_s: float = 30.0,
    retry_after_s: float = 1.0,
    seed: int = 0,
    model_name: str | None = None,
    prefix_cache_blocks: int = 200_000,
) -> ServerHandle:
    """Start serving on host:port (0 = a free port); close the returned handle when done.

    Serves `backbone` if given, else builds `backbone_name` with `backbone_options`; either
    way the server owns it and closes it with the handle.
    """
    if host != HOST:
        raise ValueError(f"navharness-serve binds {HOST} only (got {host!r})")
    faults = FaultPlan(fault_rate, fault_sequence, seed)  # validate before building anything
    backbone = backbone or build_backbone(backbone_name, backbone_options)
    server = ChatServer(
        backbone,
        model_name=model_name or backbone_name,
        latency_ms=latency_ms,
        faults=faults,
        fault_timeout_s=fault_timeout_s,
        retry_after_s=retry_after_s,
        prefix_cache_blocks=prefix_cache_blocks,
    )
    # handler_cancellation: a client that gave up (timeout fault) frees its handler;
    # shutdown_timeout: closing does not wait out a held request.
    runner = web.AppRunner(server.app(), handler_cancellation=True, shutdown_timeout=1.0, access_log=None)
    await runner.setup()
    site = web.TCPSite(runner, host, port)
    try:
        await site.start()
    except BaseException:
        await runner.cleanup()
        await backbone.aclose()
        raise
    bound = runner.addresses[0][1]
    return ServerHandle(f"http://{host}:{bound}/v1", bound, server, runner)


@asynccontextmanager
async def serve_in_background(backbone_name: str = "heuristic", **kwargs: Any) -> AsyncIterator[ServerHandle]:
    """``async with serve_in_background(...) as server:`` -> server.url; arguments as start_server."""
    handle = await start_server(backbone_name, **kwargs)
    try:
        yield handle
    finally:
        await handle.close()


def _parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="navharness-serve", description=__doc__.split("\n")[0])
    p.add_argument("--backbone", default="heuristic", help="registered backbone name (default: heuristic)")
    p.add_argument(
        "--set", dest="options", action="append", default=[], metavar="KEY=VALUE",
        help="backbone config field, repeatable (e.g. --set model=gpt-4o)",
    )
    p.add_argument("--model-name", default=None, help="name listed by /v1/models (default: the backbone name)")
    p.add_argument("--host", default=HOST, help="only 127.0.0.1 is accepted")
    p.add_argument("--port", type=int, default=8000, help="0 picks a free port (default: 8000)")
    p.add_argument("--latency-ms", type=float, default=0.0, help="delay added to every request")
    p.add_argument("--fault-rate", type=float, default=0.0, help="probability of an injected fault per request")
    p.add_argument("--fault-sequence", default="", help="comma-separated schedule for the first requests, e.g. 429,500,ok")
    p.add_argument("--fault-timeout-s", type=float, default=30.0, help="how long a 'timeout' fault holds the request")
    p.add_argument("--retry-after-s", type=float, default=1.0, help="Retry-After sent with an injected 429")
    p.add_argument("--seed", type=int, default=0, help="seed of the fault draws")
    p.add_argument("--prefix-cache-blocks", type=int, default=200_000, help="LRU bound of the simulated prompt cache")
    return p.parse_args(argv)


async def _serve(args: argparse.Namespace) -> None:
    from omegaconf import OmegaConf

    options = OmegaConf.to_container(OmegaConf.from_dotlist(args.options)) if args.options else {}
    handle = await start_server(
        args.backbone,
        backbone_options=options,
        host=args.host,
        port=args.port,
        latency_ms=args.latency_ms,
        fault_rate=args.fault_rate,
        fault_sequence=args.fault_sequence.split(",") if args.fault_sequence else (),
        fault_timeout_s=args.fault_timeout_s,
        retry_after_s=args.retry_after_s,
        seed=args.seed,
        model_name=args.model_name,
    )
    print(f"navharness-serve listening on {handle.url}", flush=True)  # first line: scripts read the port here
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, stop.set)
    try:
        await stop.wait()
    finally:
        await handle.close()


def main(argv: list[str] | None = None) -> int:
    args = _parse_args(argv)
    if args.host != HOST:
        print(f"navharness-serve: refusing --host {args.host}: it binds {HOST} only", file=sys.stderr)
        return 2
    try:
        asyncio.run(_serve(args))
    except (ValueError, OSError) as err:  # bad fault spec, unknown backbone (ConfigError), port in use
        print(f"navharness-serve: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
