"""navharness-serve: OpenAI-shaped replies, provider-like usage, faults, concurrency, the CLI."""

from __future__ import annotations

import asyncio
import base64
import json
import os
import shutil
import signal
import subprocess
import sys
import time

import aiohttp
import cv2
import numpy as np
import pytest

from navharness import registry, tokens
from navharness.serve import FAULTS, FaultPlan, main, serve_in_background, start_server

from fakes import jpeg_url  # noqa: F401  (also registers backbone=echo_test)




def user(text: str, *images: str, detail: str | None = None) -> dict:
    parts = [{"type": "text", "text": text}]
    for url in images:
        image = {"url": url} if detail is None else {"url": url, "detail": detail}
        parts.append({"type": "image_url", "image_url": image})
    return {"role": "user", "content": parts}


LONG_SYSTEM = {"role": "system", "content": " ".join(f"rule {i}: keep to the corridor and stop at the door." for i in range(200))}


async def post(session, url, body):
    async with session.post(url + "/chat/completions", json=body) as r:
        return r.status, r.headers, await r.text()


async def chat(session, url, messages, **extra):
    status, _, text = await post(session, url, {"model": "echo_test", "messages": messages, **extra})
    assert status == 200, text
    return json.loads(text)


# ---------------------------------------------------------------- tokens


def test_image_formula():
    assert tokens.image_tokens(640, 480) == 85 + 170 * 2
    assert tokens.image_tokens(1024, 1024) == 765  # 768x768: 4 tiles
    assert tokens.image_tokens(2048, 4096) == 1105  # 1024x2048 -> 768x1536: 6 tiles
    assert tokens.image_tokens(4000, 4000, "low") == 85
    assert tokens.image_tokens(None, None) == 85


def test_image_size_from_header_only():
    url = jpeg_url(333, 222)
    assert tokens.data_url_size(url) == (333, 222)
    ok, png = cv2.imencode(".png", np.zeros((20, 30, 3), np.uint8))
    assert tokens.data_url_size("data:image/png;base64," + base64.b64encode(png.tobytes()).decode()) == (30, 20)
    assert tokens.data_url_size("data:image/jpeg;base64,bm90IGFuIGltYWdl") is None
    assert tokens.data_url_size("https://example.com/a.jpg") is None


def test_prefix_cache_blocks_and_bound():
    cache = tokens.PrefixCache(max_blocks=1000)
    a = list(range(2000))
    assert cache.lookup_and_store(tokens.block_hashes(a)) == 0
    b = a[:1500] + [7] * 500
    assert cache.lookup_and_store(tokens.block_hashes(b)) == 1408  # 11 whole blocks of the 1500 shared
    assert cache.lookup_and_store(tokens.block_hashes(a[:1000] + [9] * 100)) == 0  # < 1024 shared
    small = tokens.PrefixCache(max_blocks=10)
    small.lookup_and_store(tokens.block_hashes(a))
    assert len(small) == 10


def test_fault_plan():
    plan = FaultPlan(0.0, ["429", "ok", "timeout"])
    assert [plan.next() for _ in range(5)] == ["429", "ok", "timeout", "ok", "ok"]
    a, b = FaultPlan(0.5, seed=3), FaultPlan(0.5, seed=3)
    draws = [a.next() for _ in range(40)]
    assert draws == [b.next() for _ in range(40)]  # seeded
    assert "ok" in draws and set(draws) - {"ok"} <= set(FAULTS)
    with pytest.raises(ValueError):
        FaultPlan(0.0, ["404"])


# ---------------------------------------------------------------- server


async def test_models_and_completion_shape():
    async with serve_in_background("echo_test") as server, aiohttp.ClientSession() as s:
        async with s.get(server.url + "/models") as r:
            models = await r.json()
        assert [m["id"] for m in models["data"]] == ["echo_test"]
        messages = [{"role": "system", "content": "be brief"}, user("go to the kitchen")]
        reply = await chat(s, server.url, messages, temperature=0.3, seed=5)
        assert reply["object"] == "chat.completion" and reply["model"] == "echo_test"
        choice = reply["choices"][0]
        assert choice["finish_reason"] == "stop"
        body = json.loads(choice["message"]["content"])
        assert body == {"n_messages": 2, "images": 0, "last": "go to the kitchen", "temperature": 0.3, "seed": 5}
        usage = reply["usage"]
        assert usage["prompt_tokens"] == tokens.prompt_tokens(messages).count
        assert usage["completion_tokens"] == tokens.count_text(choice["message"]["content"])
        assert usage["total_tokens"] == usage["prompt_tokens"] + usage["completion_tokens"]
        assert usage["prompt_tokens_details"]["cached_tokens"] == 0


async def test_images_counted_by_formula():
    async with serve_in_background("echo_test") as server, aiohttp.ClientSession() as s:
        text_only = (await chat(s, server.url, [user("look")]))["usage"]
        two = (await chat(s, server.url, [user("look", jpeg_url(seed=1), jpeg_url(seed=2))]))["usage"]
        low = (await chat(s, server.url, [user("look", jpeg_url(seed=3), detail="low")]))["usage"]
    assert two["prompt_tokens_details"]["image_tokens"] == 2 * 425
    assert two["prompt_tokens"] == text_only["prompt_tokens"] + 850
    assert low["prompt_tokens"] == text_only["prompt_tokens"] + 85


async def test_prefix_caching_like_openai():
    async with serve_in_background("echo_test") as server, aiohttp.ClientSession() as s:
        frame = jpeg_url(seed=4)
        first = (await chat(s, server.url, [LONG_SYSTEM, user("step 1", frame)]))["usage"]
        second = (await chat(s, server.url, [LONG_SYSTEM, user("step 1", frame), user("step 2")]))["usage"]
        other_image = (await chat(s, server.url, [{"role": "system", "content": "x"}, user("step 1", jpeg_url(seed=5))]))["usage"]
        short = [user("short prompt")]
        await chat(s, server.url, short)
        short_again = (await chat(s, server.url, short))["usage"]
    assert first["prompt_tokens"] > 1024 and first["prompt_tokens_details"]["cached_tokens"] == 0
    cached = second["prompt_tokens_details"]["cached_tokens"]
    assert cached >= 1024 and cached % 128 == 0 and cached <= first["prompt_tokens"]
    assert first["prompt_tokens"] - cached < 128 + 10  # all of the shared prefix but the last partial block
    assert other_image["prompt_tokens_details"]["cached_tokens"] == 0
    assert short_again["prompt_tokens_details"]["cached_tokens"] == 0  # under 1024 tokens: never cached


async def test_tool_calls_and_max_tokens():
    tools = [{"type": "function", "function": {"name": "move", "parameters": {"type": "object", "properties": {}}}}]
    async with serve_in_background("echo_test") as server, aiohttp.ClientSession() as s:
        reply = await chat(s, server.url, [user("go")], tools=tools)
        cut = await chat(s, server.url, [user("go")], max_tokens=3)
    choice = reply["choices"][0]
    assert choice["finish_reason"] == "tool_calls"
    assert choice["message"]["tool_calls"][0]["function"] == {"name": "move", "arguments": '{"n": 1}'}
    assert cut["choices"][0]["finish_reason"] == "length" and cut["usage"]["completion_tokens"] == 3


async def test_fault_schedule():
    seq = ["429", "500", "malformed", "truncated", "empty", "ok"]
    async with serve_in_background("echo_test", fault_sequence=seq, retry_after_s=2) as server, aiohttp.ClientSession() as s:
        body = {"model": "echo_test", "messages": [user("a fairly long instruction to be cut in half")]}
        results = [await post(s, server.url, body) for _ in seq]
        assert server.stats.requests == 6
        assert server.stats.faults == {"429": 1, "500": 1, "malformed": 1, "truncated": 1, "empty": 1}
    (s429, h429, _), (s500, _, _), (s_bad, _, bad), (_, _, trunc), (_, _, empty), (s_ok, _, ok) = results
    assert s429 == 429 and h429["Retry-After"] == "2" and s500 == 500 and s_ok == 200
    assert s_bad == 200
    with pytest.raises(json.JSONDecodeError):
        json.loads(bad)
    trunc, ok, empty = json.loads(trunc), json.loads(ok), json.loads(empty)
    assert trunc["choices"][0]["finish_reason"] == "length"
    assert trunc["usage"]["completion_tokens"] == ok["usage"]["completion_tokens"] // 2
    assert empty["choices"] == [] and empty["usage"]["prompt_tokens"] == ok["usage"]["prompt_tokens"]


async def test_timeout_fault_is_bounded_and_cancellable():
    async with serve_in_background("echo_test", fault_sequence=["timeout", "timeout"], fault_timeout_s=0.4) as server:
        async with aiohttp.ClientSession() as s:
            t0 = time.monotonic()
            status, _, _ = await post(s, server.url, {"messages": [user("x")]})
            assert status == 504 and 0.4 <= time.monotonic() - t0 < 2.0
        # A client that gives up early does not keep the server from closing promptly.
        async with aiohttp.ClientSession(timeout=aiohttp.ClientTimeout(total=0.1)) as s:
            with pytest.raises(asyncio.TimeoutError):
                await post(s, server.url, {"messages": [user("x")]})
    assert server.stats.in_flight == 0


async def test_bad_requests():
    async with serve_in_background("echo_test") as server, aiohttp.ClientSession() as s:
        async with s.post(server.url + "/chat/completions", data=b"{not json") as r:
            assert r.status == 400
        assert (await post(s, server.url, {"messages": []}))[0] == 400
        assert (await post(s, server.url, {"messages": [user("x")], "stream": True}))[0] == 400


async def test_sixteen_concurrent_requests_are_not_serialised():
    frames = [jpeg_url(seed=i, noise=False) for i in range(8)]
    messages = [LONG_SYSTEM] + [user(f"step {i}", f) for i, f in enumerate(frames)]
    async with serve_in_background("echo_test", latency_ms=200) as server, aiohttp.ClientSession() as s:
        await chat(s, server.url, [user("warm up")])
        t0 = time.monotonic()
        replies = await asyncio.gather(*(chat(s, server.url, messages + [user(f"call {i}")]) for i in range(16)))
        elapsed = time.monotonic() - t0
        assert server.stats.max_in_flight == 16
    assert all(r["usage"]["prompt_tokens_details"]["image_tokens"] == 8 * 425 for r in replies)
    assert elapsed < 1.5, elapsed  # serialised it would take 16 * 0.2 = 3.2 s


async def test_host_other_than_loopback_is_refused():
    with pytest.raises(ValueError):
        await start_server("echo_test", host="0.0.0.0")
    assert main(["--host", "0.0.0.0"]) == 2


# ---------------------------------------------------------------- the console script


def _console_script() -> str | None:
    return shutil.which("navharness-serve", path=os.path.dirname(sys.executable)) or shutil.which("navharness-serve")


def test_console_script_refuses_and_reports():
    exe = _console_script()
    if exe is None:
        pytest.skip("navharness-serve is not installed")
    bad_host = subprocess.run([exe, "--host", "0.0.0.0"], capture_output=True, text=True, timeout=60)
    assert bad_host.returncode == 2 and "127.0.0.1" in bad_host.stderr
    unknown = subprocess.run([exe, "--backbone", "no_such_backbone", "--port", "0"], capture_output=True, text=True, timeout=60)
    assert unknown.returncode == 2 and "unknown backbone" in unknown.stderr


def _serve_subprocess(cmd: list[str], cwd: str | None = None):
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=cwd)
    try:
        line = proc.stdout.readline().strip()
        assert line.startswith("navharness-serve listening on http://127.0.0.1:"), (line, proc.stderr.read() if proc.poll() is not None else "")
        url = line.rsplit(" ", 1)[1]

        async def probe():
            async with aiohttp.ClientSession() as s:
                async with s.get(url + "/models") as r:
                    models = await r.json()
                return models, await chat(s, url, [user("hello")])

        result = asyncio.run(probe())
    finally:
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=20)  # waits, and closes the pipes
    assert proc.returncode == 0, err
    return result


def test_main_in_a_subprocess():
    """The whole CLI cycle: bind a free port, print it first, serve, stop cleanly on SIGTERM."""
    code = (
        "import sys; sys.path.insert(0, 'tests'); import fakes; from navharness.serve import main;"
        "sys.exit(main(['--backbone', 'echo_test', '--port', '0', '--latency-ms', '1']))"
    )
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    models, reply = _serve_subprocess([sys.executable, "-c", code], cwd=root)
    assert models["data"][0]["id"] == "echo_test"
    assert reply["usage"]["prompt_tokens"] > 0


def test_console_script_serves_heuristic():
    exe = _console_script()
    try:
        registry.get("backbone", "heuristic")
    except (registry.ConfigError, ImportError):
        pytest.skip("the heuristic backbone is not available yet")
    if exe is None:
        pytest.skip("navharness-serve is not installed")
    models, reply = _serve_subprocess([exe, "--port", "0"])
    assert models["data"][0]["id"] == "heuristic"
    assert reply["choices"][0]["message"]["role"] == "assistant"
