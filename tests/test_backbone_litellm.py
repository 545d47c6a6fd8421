"""The litellm backbone over real HTTP against navharness-serve (and a fake Anthropic endpoint)."""

from __future__ import annotations

import asyncio
import glob
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
from aiohttp import web
from omegaconf import OmegaConf

from navharness import registry, tokens
from navharness.backbone import BackboneError
from navharness.plugins.backbones.litellm import LiteLLMConfig, normalise_usage
from navharness.serve import serve_in_background

from fakes import jpeg_url  # noqa: F401  (also registers backbone=echo_test)




def user(text: str, *images: str) -> dict:
    parts = [{"type": "text", "text": text}] + [{"type": "image_url", "image_url": {"url": u}} for u in images]
    return {"role": "user", "content": parts}


LONG_SYSTEM = {"role": "system", "content": " ".join(f"rule {i}: keep to the corridor and stop at the door." for i in range(200))}

ROOT = Path(__file__).resolve().parents[1]
SECRET = "sk-test-NAVHARNESS-0123456789abcdef"
FAST = {"backoff_base_s": 0.01, "backoff_max_s": 0.05, "timeout_s": 5.0, "max_retries": 3}


def backbone(url: str, **over):
    node = {"name": "litellm", "model": "hosted_vllm/echo_test", "api_base": url, "require_api_key": False, **FAST, **over}
    return registry.build("backbone", node)


async def call(url: str, messages=None, **over):
    bb = backbone(url, **over)
    try:
        return await bb.complete(messages or [user("go to the door")])
    finally:
        await bb.aclose()


async def test_text_and_usage_parsed():
    messages = [{"role": "system", "content": "be brief"}, user("go to the door")]
    async with serve_in_background("echo_test") as server:
        c = await call(server.url, messages)
    assert json.loads(c.text)["last"] == "go to the door" and json.loads(c.text)["temperature"] == 0.0
    assert c.usage.input_tokens == tokens.prompt_tokens(messages).count
    assert c.usage.output_tokens == tokens.count_text(c.text)
    assert c.usage.complete and c.usage.cached_tokens == 0 and c.usage.cost == 0.0  # hosted model: no price
    assert c.usage.raw["prompt_tokens"] == c.usage.input_tokens
    assert c.retries == 0 and c.model == "echo_test" and not c.cached_response and c.latency_s > 0


async def test_cached_tokens_of_a_shared_prefix():
    frame = jpeg_url(seed=1)
    async with serve_in_background("echo_test") as server:
        bb = backbone(server.url)
        first = await bb.complete([LONG_SYSTEM, user("step 1", frame)])
        second = await bb.complete([LONG_SYSTEM, user("step 1", frame), user("step 2")])
        await bb.aclose()
    assert first.usage.cached_tokens == 0 and first.usage.input_tokens > 1024
    assert second.usage.cached_tokens >= 1024 and second.usage.cached_tokens % 128 == 0
    assert second.usage.cached_tokens <= first.usage.input_tokens < second.usage.input_tokens


async def test_images_counted():
    async with serve_in_background("echo_test") as server:
        plain = await call(server.url, [user("look")])
        two = await call(server.url, [user("look", jpeg_url(seed=2), jpeg_url(seed=3))])
    assert two.usage.input_tokens - plain.usage.input_tokens == 2 * 425
    assert two.usage.raw["prompt_tokens_details"]["image_tokens"] == 850


async def test_openai_model_is_priced_with_cache_discount(monkeypatch):
    monkeypatch.setenv("NAVHARNESS_TEST_KEY", SECRET)
    async with serve_in_background("echo_test") as server:
        bb = backbone(server.url, model="openai/gpt-4o", api_key_env="NAVHARNESS_TEST_KEY")
        try:
            first = await bb.complete([LONG_SYSTEM, user("a")])
            second = await bb.complete([LONG_SYSTEM, user("a"), user("b")])
        finally:
            await bb.aclose()
    assert first.usage.cost > 0 and second.usage.cached_tokens > 0
    per_token = lambda c: c.usage.cost / c.usage.total_tokens  # noqa: E731
    assert per_token(second) < per_token(first)  # cached input is billed at a discount


async def test_prices_from_the_config_price_a_hosted_model_exactly():
    prices = {"input_cost_per_mtok": 2.0, "output_cost_per_mtok": 8.0, "cached_input_cost_per_mtok": 0.5}
    async with serve_in_background("echo_test") as server:
        bb = backbone(server.url, model="hosted_vllm/priced_test", **prices)
        try:
            first = await bb.complete([LONG_SYSTEM, user("a")])
            second = await bb.complete([LONG_SYSTEM, user("a"), user("b")])
        finally:
            await bb.aclose()
    for c in (first, second):
        u = c.usage
        expected = ((u.input_tokens - u.cached_tokens) * 2.0 + u.cached_tokens * 0.5 + u.output_tokens * 8.0) / 1e6
        assert u.cost == pytest.approx(expected, rel=1e-9)
    assert first.usage.cached_tokens == 0 and second.usage.cached_tokens >= 1024


async def test_an_input_price_alone_prices_cache_reads_as_input_and_output_at_zero():
    async with serve_in_background("echo_test") as server:
        bb = backbone(server.url, model="hosted_vllm/input_priced_test", input_cost_per_mtok=3.0)
        try:
            await bb.complete([LONG_SYSTEM, user("a")])
            c = await bb.complete([LONG_SYSTEM, user("a"), user("b")])
        finally:
            await bb.aclose()
    assert c.usage.cached_tokens > 0 and c.usage.output_tokens > 0
    assert c.usage.cost == pytest.approx(c.usage.input_tokens * 3.0 / 1e6, rel=1e-9)


async def test_prices_of_one_job_do_not_leak_into_the_next(monkeypatch):
    """A sweep runs its jobs in one process: an override ends with its backbone's job."""
    monkeypatch.setenv("NAVHARNESS_TEST_KEY", SECRET)
    messages = [user("a")]  # short: no prefix cache, every input token at the input price
    key = {"model": "openai/gpt-4o", "api_key_env": "NAVHARNESS_TEST_KEY"}
    async with serve_in_background("echo_test") as server:
        before = await call(server.url, messages, **key)
        overridden = await call(server.url, messages, **key, input_cost_per_mtok=1000.0)
        after = await call(server.url, messages, **key)
    assert before.usage.cost > 0 and before.usage.input_tokens == overridden.usage.input_tokens
    # the override replaces the map's input price (2.5 per million) with 1000 per million
    assert overridden.usage.cost - before.usage.cost == pytest.approx(before.usage.input_tokens * 1e-3, rel=0.01)
    assert after.usage.cost == pytest.approx(before.usage.cost, rel=1e-12)


def test_a_negative_price_is_a_config_error():
    with pytest.raises(registry.ConfigError, match="backbone.input_cost_per_mtok must be a finite price >= 0"):
        backbone("http://127.0.0.1:9/v1", model="hosted_vllm/priced_test", input_cost_per_mtok=-1.0)


async def test_tool_calls_returned():
    tools = [{"type": "function", "function": {"name": "move", "parameters": {"type": "object", "properties": {}}}}]
    async with serve_in_background("echo_test") as server:
        bb = backbone(server.url)
        c = await bb.complete([user("go")], tools=tools)
        no_tools = backbone(server.url, supports_tools=False)
        plain = await no_tools.complete([user("go")], tools=tools)
        await bb.aclose()
        await no_tools.aclose()
    assert c.tool_calls == [{"id": "call_0", "type": "function", "function": {"name": "move", "arguments": '{"n": 1}'}}]
    assert plain.tool_calls == []


async def test_retries_after_faults_and_no_double_counting():
    async with serve_in_background("echo_test", fault_sequence=["429", "500", "ok"], retry_after_s=0) as server:
        retried = await call(server.url)
        assert server.stats.requests == 3
        clean = await call(server.url)
    assert retried.retries == 2 and clean.retries == 0
    assert retried.usage.complete and retried.usage.input_tokens == clean.usage.input_tokens  # failed attempts cost 0


async def test_an_attempt_with_usage_but_no_answer_still_counts():
    async with serve_in_background("echo_test", fault_sequence=["empty", "ok"]) as server:
        c = await call(server.url)
        clean = await call(server.url)
    assert c.retries == 1 and c.usage.complete
    assert c.usage.input_tokens == 2 * clean.usage.input_tokens  # the empty reply billed its prompt
    assert c.usage.output_tokens == clean.usage.output_tokens


async def test_malformed_body_is_retried_and_marks_usage_unknown():
    async with serve_in_background("echo_test", fault_sequence=["malformed", "ok"]) as server:
        c = await call(server.url)
    assert c.retries == 1 and json.loads(c.text)["last"] == "go to the door"
    assert not c.usage.complete  # the broken reply may have been billed: the record says it is unknown


async def test_bounded_retries_raise_backbone_error():
    async with serve_in_background("echo_test", fault_sequence=["500"] * 10) as server:
        with pytest.raises(BackboneError) as info:
            await call(server.url, max_retries=2)
        assert server.stats.requests == 3
    assert info.value.retries == 2 and "3 attempt(s)" in str(info.value)
    assert info.value.usage.input_tokens == 0 and info.value.usage.complete


async def test_retry_after_is_honoured():
    async with serve_in_background("echo_test", fault_sequence=["429", "ok"], retry_after_s=0.3) as server:
        t0 = time.monotonic()
        c = await call(server.url, backoff_max_s=1.0)
    assert c.retries == 1 and time.monotonic() - t0 >= 0.3


async def test_per_attempt_timeout():
    async with serve_in_background("echo_test", fault_sequence=["timeout", "ok"], fault_timeout_s=5) as server:
        t0 = time.monotonic()
        c = await call(server.url, timeout_s=0.4)
        assert c.retries == 1 and time.monotonic() - t0 < 3.0
        assert not c.usage.complete  # a timed-out attempt may have been billed
    async with serve_in_background("echo_test", fault_sequence=["timeout"] * 3, fault_timeout_s=5) as server:
        with pytest.raises(BackboneError, match="timeout"):
            await call(server.url, timeout_s=0.3, max_retries=1)


async def test_concurrency_limit():
    async with serve_in_background("echo_test", latency_ms=150) as server:
        bb = backbone(server.url, concurrency=2)
        t0 = time.monotonic()
        await asyncio.gather(*(bb.complete([user(f"call {i}")]) for i in range(6)))
        elapsed = time.monotonic() - t0
        await bb.aclose()
        assert server.stats.max_in_flight == 2
    assert elapsed >= 3 * 0.15


async def test_response_cache_replays_without_a_request(tmp_path):
    cache = str(tmp_path / "responses")
    messages = [LONG_SYSTEM, user("step", jpeg_url(seed=4))]
    async with serve_in_background("echo_test", fault_sequence=["500", "ok"]) as server:
        first = await call(server.url, messages, cache_dir=cache)
        assert server.stats.requests == 2
        again = await call(server.url, messages, cache_dir=cache)  # a new backbone, same cache
        assert server.stats.requests == 2
        other = await call(server.url, messages, cache_dir=cache, temperature=0.5)
        assert server.stats.requests == 3
    assert again.cached_response and not first.cached_response and not other.cached_response
    for field in ("text", "usage", "retries", "model", "tool_calls", "latency_s"):
        assert getattr(again, field) == getattr(first, field), field
    assert again.usage.raw == first.usage.raw and again.retries == 1
    files = sorted(os.listdir(cache))
    assert len(files) == 2 and all(f.endswith(".json") and not f.startswith(".tmp") for f in files)


async def test_damaged_cache_entry_is_a_miss(tmp_path):
    async with serve_in_background("echo_test") as server:
        await call(server.url, cache_dir=str(tmp_path))
        (entry,) = tmp_path.iterdir()
        entry.write_text("{broken")
        c = await call(server.url, cache_dir=str(tmp_path))
        assert server.stats.requests == 2 and not c.cached_response
    assert json.loads(entry.read_text())["text"] == c.text  # rewritten


# ---------------------------------------------------------------- keys


def test_missing_key_is_a_config_error(monkeypatch):
    monkeypatch.delenv("OPENAI_API_KEY", raising=False)
    node = OmegaConf.load(ROOT / "conf/backbone/openai.yaml")
    with pytest.raises(registry.ConfigError, match="backbone=openai needs the environment variable OPENAI_API_KEY"):
        registry.build("backbone", node)
    with pytest.raises(registry.ConfigError, match="OPENAI_API_KEY"):  # no variable named: litellm knows the provider's
        registry.build("backbone", {"name": "litellm", "model": "gpt-4o"})
    monkeypatch.setenv("OPENAI_API_KEY", SECRET)
    bb = registry.build("backbone", node)
    assert SECRET not in repr(bb) and SECRET not in repr(bb.cfg)


async def test_key_never_leaks(monkeypatch):
    """The provider echoes the key in its 401 body (as OpenAI does); it must not reach us."""
    monkeypatch.setenv("NAVHARNESS_TEST_KEY", SECRET)
    seen = []

    async def handler(request):
        seen.append(request.headers.get("Authorization", ""))
        key = seen[-1].removeprefix("Bearer ")
        if len(seen) == 1:
            return web.json_response({"error": {"message": f"Incorrect API key provided: {key}"}}, status=401)
        return web.json_response(
            {"id": "c", "object": "chat.completion", "created": 0, "model": "m",
             "choices": [{"index": 0, "message": {"role": "assistant", "content": "ok"}, "finish_reason": "stop"}],
             "usage": {"prompt_tokens": 3, "completion_tokens": 1, "total_tokens": 4}}
        )

    app = web.Application()
    app.router.add_post("/v1/chat/completions", handler)
    runner = web.AppRunner(app)
    await runner.setup()
    await web.TCPSite(runner, "127.0.0.1", 0).start()
    url = f"http://127.0.0.1:{runner.addresses[0][1]}/v1"
    bb = backbone(url, model="openai/m", api_key_env="NAVHARNESS_TEST_KEY", require_api_key=True)
    try:
        with pytest.raises(BackboneError) as info:
            await bb.complete([user("x")])
        c = await bb.complete([user("x")])
    finally:
        await bb.aclose()
        await runner.cleanup()
    assert seen[0] == f"Bearer {SECRET}"  # it was sent, from the environment
    assert info.value.retries == 0  # a 401 is not retried
    text = str(info.value) + repr(info.value) + repr(info.value.args) + repr(info.value.usage)
    assert "AuthenticationError" in text and SECRET not in text and SECRET[:12] not in text
    assert info.value.__cause__ is None and info.value.__context__ is None
    assert SECRET not in repr(c) + repr(c.usage.raw) + repr(bb) + repr(vars(bb))


# ---------------------------------------------------------------- usage normalisation


async def test_anthropic_usage_includes_cache_reads_and_writes(monkeypatch):
    """Anthropic's input_tokens exclude the cache; ours include reads and writes."""
    monkeypatch.setenv("ANTHROPIC_API_KEY", SECRET)

    async def messages(request):
        return web.json_response(
            {"id": "msg_1", "type": "message", "role": "assistant", "model": "claude-sonnet-4-5",
             "content": [{"type": "text", "text": "hi"}], "stop_reason": "end_turn", "stop_sequence": None,
             "usage": {"input_tokens": 10, "cache_read_input_tokens": 1000, "cache_creation_input_tokens": 200, "output_tokens": 5}}
        )

    app = web.Application()
    app.router.add_post("/v1/messages", messages)
    runner = web.AppRunner(app)
    await runner.setup()
    await web.TCPSite(runner, "127.0.0.1", 0).start()
    node = OmegaConf.load(ROOT / "conf/backbone/anthropic.yaml")
    node.api_base = f"http://127.0.0.1:{runner.addresses[0][1]}"
    bb = registry.build("backbone", node)
    try:
        c = await bb.complete([{"role": "system", "content": "s"}, user("x")], seed=1)  # seed: dropped, not an error
    finally:
        await bb.aclose()
        await runner.cleanup()
    u = c.usage
    assert (u.input_tokens, u.cached_tokens, u.cache_write_tokens, u.output_tokens) == (1210, 1000, 200, 5)
    assert u.cost == pytest.approx(10 * 3e-6 + 1000 * 0.3e-6 + 200 * 3.75e-6 + 5 * 15e-6, rel=0.3)


def test_normalise_usage_shapes():
    from litellm.types.utils import Usage as LUsage  # litellm is already imported by the tests above

    assert not normalise_usage(None).complete
    assert not normalise_usage(LUsage(prompt_tokens=0, completion_tokens=0)).complete
    openai = LUsage(
        prompt_tokens=2000, completion_tokens=300, prompt_tokens_details={"cached_tokens": 1024},
        completion_tokens_details={"reasoning_tokens": 200},
    )
    u = normalise_usage(openai)
    assert (u.input_tokens, u.cached_tokens, u.output_tokens, u.reasoning_tokens) == (2000, 1024, 300, 200)
    assert u.total_tokens == 2300  # reasoning inside output, never twice
    # A litellm that did not fold cache reads into prompt_tokens: input never below the cache.
    legacy = LUsage(prompt_tokens=10, completion_tokens=5, cache_read_input_tokens=1000, cache_creation_input_tokens=200)
    assert normalise_usage(legacy).input_tokens == 1200


# ---------------------------------------------------------------- presets and import cost


def test_presets_validate_and_cover_every_field():
    fields = set(LiteLLMConfig.__dataclass_fields__)
    presets = {Path(p).stem: OmegaConf.load(p) for p in glob.glob(str(ROOT / "conf/backbone/*.yaml"))}
    assert {"openai", "anthropic", "gemini", "qwen", "vllm", "ollama"} <= set(presets)
    for name in ("openai", "anthropic", "gemini", "qwen", "vllm", "ollama"):
        node = presets[name]
        assert node.name == "litellm" and node.preset == name
        assert set(node) == fields, name  # every field is there, so any can be overridden from the CLI
        registry.validate("backbone", node)
    for name in ("vllm", "ollama"):  # no key needed
        registry.build("backbone", presets[name])


def test_module_import_does_not_import_litellm():
    code = "import sys, navharness.plugins.backbones.litellm as m; print('litellm' in sys.modules, m.os.environ['LITELLM_LOCAL_MODEL_COST_MAP'])"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert out.stdout.split() == ["False", "True"], out.stderr


async def test_sixteen_calls_in_flight_at_once():
    async with serve_in_background("echo_test", latency_ms=200) as server:
        bb = backbone(server.url, concurrency=16)
        await bb.complete([user("warm up")])
        t0 = time.monotonic()
        done = await asyncio.gather(*(bb.complete([LONG_SYSTEM, user(f"call {i}")]) for i in range(16)))
        elapsed = time.monotonic() - t0
        await bb.aclose()
        assert server.stats.max_in_flight == 16
    assert elapsed < 1.5, elapsed  # one at a time it would take 3.2 s
    assert all(c.usage.complete and c.retries == 0 for c in done)


async def test_truncated_reply_is_returned_not_retried():
    async with serve_in_background("echo_test", fault_sequence=["truncated"]) as server:
        cut = await call(server.url)
        whole = await call(server.url)
    assert cut.retries == 0 and whole.text.startswith(cut.text) and len(cut.text) < len(whole.text)
    assert cut.usage.output_tokens == whole.usage.output_tokens // 2
