"""The litellm backbone: any provider litellm speaks (OpenAI, Anthropic, Gemini, DashScope,
OpenRouter, vLLM / any OpenAI-compatible server, Ollama), selected by ``backbone=openai`` etc.

Design choices, in the order a call meets them:

* litellm is imported on first construction, never at module import (it costs ~3 s), with
  ``LITELLM_LOCAL_MODEL_COST_MAP=True`` so it does not fetch its cost map from the network,
  and quietened (no debug banners, no message logging, its loggers at ERROR).
* API keys come only from the environment variable named by ``api_key_env`` and are read
  at call time; they never enter the config, a log line, an exception or a Completion.
  ``require_api_key`` makes a missing key a ConfigError when the backbone is built.
* Response cache (opt-in, ``cache_dir``): one JSON file per sha256 of the canonical JSON of
  (model, messages, tools, temperature, seed, max_tokens, extra). A hit makes no request and
  returns the stored Completion unchanged (text, tool calls, usage, retries, latency, model)
  except ``cached_response=True``. Replay accounting: the usage is the *original* call's, so a
  replayed run reproduces its token and cost tables exactly; the money a replay spends is 0,
  and ``Completion.cached_response`` is how a consumer tells a replay apart.
* Retries (ours only: litellm's and the OpenAI SDK's own retries are off): 429, 408/409/425,
  5xx, timeouts, connection errors and unparseable or choice-less replies are retried up to
  ``max_retries`` times with exponential backoff, full-range jitter in [d/2, d] and
  ``Retry-After`` honoured up to ``backoff_max_s``. Other 4xx fail at once.
  ``timeout_s`` bounds each attempt. Every attempt's usage is summed into the Completion
  (or into BackboneError.usage). An attempt that got no usage back counts as zero, except a
  timeout or an unparseable 200 reply: the provider may have billed it, so the record is marked
  ``complete=False``.
* Usage normalisation: litellm maps every provider onto OpenAI's semantics, which are the
  paper's: ``prompt_tokens`` includes cache reads and writes (for Anthropic litellm adds
  ``cache_read_input_tokens`` and ``cache_creation_input_tokens`` to Anthropic's
  ``input_tokens``; for Gemini ``promptTokenCount`` already includes cached content) and
  ``completion_tokens`` includes reasoning (Gemini's thoughts are added by litellm). We take
  input = prompt_tokens, never less than cached + cache writes (a guard in case a litellm
  version stops adding them), cached from ``prompt_tokens_details.cached_tokens`` (or
  ``cache_read_input_tokens``), cache writes from ``cache_creation_tokens`` /
  ``cache_creation_input_tokens``, output = completion_tokens (never less than reasoning).
  ``raw`` keeps litellm's usage object as a dict (the fields it passes through from the
  provider included) of the attempt that answered; the counted fields are summed over attempts.
  A reply without usage (all zero) gives ``complete=False``.
  Cost comes from litellm's local cost map, or from ``input_cost_per_mtok`` / ``output_cost_per_mtok``
  / ``cached_input_cost_per_mtok`` (USD per million tokens; for self-hosted or new models, or to
  override the map), registered with litellm once at construction; each backbone starts again from
  litellm's own entry, so one sweep job's prices never carry into the next. A model with neither is
  registered at price 0 with one warning: litellm otherwise searches its whole map for a price on
  every call (about 1 ms of CPU each, serialised with every other episode's work).
"""

from __future__ import annotations

import asyncio
import copy
import hashlib
import json
import logging
import math
import os
import random
import re
import tempfile
import time
from dataclasses import dataclass, field
from typing import Any, Optional

from omegaconf import MISSING

from navharness.backbone import BackboneError, Completion, Message
from navharness.registry import ConfigError, register
from navharness.usage import Usage

# Before anything can import litellm (it would otherwise fetch the cost map from the network).
os.environ.setdefault("LITELLM_LOCAL_MODEL_COST_MAP", "True")

log = logging.getLogger(__name__)

CACHE_VERSION = 1


@dataclass
class LiteLLMConfig:
    name: str = "litellm"
    model: str = MISSING  # a litellm model name, e.g. gpt-4o, anthropic/claude-sonnet-4-5, hosted_vllm/NAME
    preset: str = ""  # which conf/backbone file this came from; only used in messages
    api_base: Optional[str] = None
    api_key_env: Optional[str] = None  # the environment variable holding the key (never the key)
    require_api_key: bool = True
    temperature: Optional[float] = 0.0  # null: do not send one (models that only accept their default)
    max_tokens: int = 1024
    timeout_s: float = 60.0  # per attempt
    max_retries: int = 4
    backoff_base_s: float = 0.5
    backoff_max_s: float = 8.0
    concurrency: int = 8  # calls in flight at once through this backbone
    cache_dir: Optional[str] = None  # on-disk response cache; off when null
    supports_tools: bool = True  # False: `tools` are not sent (the caller must use a text protocol)
    extra: dict[str, Any] = field(default_factory=dict)  # extra keyword arguments for litellm.acompletion
    # USD per million tokens; null: litellm's cost map (0 for a model it does not know)
    input_cost_per_mtok: Optional[float] = None
    output_cost_per_mtok: Optional[float] = None
    cached_input_cost_per_mtok: Optional[float] = None  # cache reads; null: the map's, else the input price


_litellm: Any = None
_MAP_ENTRIES: dict[str, Any] = {}  # model -> litellm's cost-map entry before we registered any price (None: unknown)
_OVERRIDDEN: set[str] = set()  # models of the map that some backbone gave its own prices
_PRICE_KEYS = {"input_cost_per_mtok": "input_cost_per_token", "output_cost_per_mtok": "output_cost_per_token",
               "cached_input_cost_per_mtok": "cache_read_input_token_cost"}  # ours (per million) -> litellm's (per token)


def _import_litellm() -> Any:
    global _litellm
    if _litellm is None:
        os.environ.setdefault("LITELLM_LOCAL_MODEL_COST_MAP", "True")
        import litellm

        litellm.suppress_debug_info = True  # no "Give Feedback / Get Help" banners on stdout
        litellm.set_verbose = False
        # Message logging stays on: no callbacks are registered, and its redaction deep-copies every
        # request (frames included). Keys travel in headers, never in messages.
        litellm.turn_off_message_logging = False
        litellm.redact_messages_in_exceptions = True
        litellm.disable_hf_tokenizer_download = True
        litellm.telemetry = False
        for name in ("LiteLLM", "LiteLLM Router", "LiteLLM Proxy"):
            logging.getLogger(name).setLevel(logging.ERROR)
        _litellm = litellm
    return _litellm


_KEYLIKE = re.compile(r"\b(sk-)[A-Za-z0-9_\-]{8,}|(Bearer\s+)\S+")


def _scrub(text: str, secret: str | None) -> str:
    """Drop the key (and anything key-shaped) from a message; keep it one reasonable line."""
    if secret and len(secret) >= 4:
        text = text.replace(secret, "***")
    text = _KEYLIKE.sub(lambda m: (m.group(1) or m.group(2)) + "***", text)
    text = " ".join(text.split())
    return text[:600]


def _int(x: Any) -> int:
    try:
        return int(x or 0)
    except (TypeError, ValueError):
        return 0


def normalise_usage(u: Any) -> Usage:
    """litellm's (OpenAI-shaped) usage object -> navharness Usage; see the module docstring."""
    if u is None:
        return Usage(complete=False)
    raw = u.model_dump(exclude_none=True) if hasattr(u, "model_dump") else dict(u)
    prompt, completion = _int(getattr(u, "prompt_tokens", 0)), _int(getattr(u, "completion_tokens", 0))
    if prompt == 0 and completion == 0:
        return Usage(complete=False, raw=raw)
    pd = getattr(u, "prompt_tokens_details", None)
    cd = getattr(u, "completion_tokens_details", None)
    cached = _int(getattr(pd, "cached_tokens", 0)) or _int(getattr(u, "cache_read_input_tokens", 0))
    write = (
        _int(getattr(pd, "cache_creation_tokens", 0))
        or _int(getattr(pd, "cache_write_tokens", 0))
        or _int(getattr(u, "cache_creation_input_tokens", 0))
    )
    reasoning = _int(getattr(cd, "reasoning_tokens", 0))
    return Usage(
        input_tokens=max(prompt, cached + write),
        cached_tokens=cached,
        cache_write_tokens=write,
        output_tokens=max(completion, reasoning),
        reasoning_tokens=reasoning,
        raw=raw,
    )


def _tool_calls(msg: Any) -> list[dict[str, Any]]:
    out = []
    for tc in getattr(msg, "tool_calls", None) or []:
        fn = getattr(tc, "function", None)
        out.append(
            {
                "id": getattr(tc, "id", None) or f"call_{len(out)}",
                "type": "function",
                "function": {"name": getattr(fn, "name", "") or "", "arguments": getattr(fn, "arguments", "") or ""},
            }
        )
    return out


def _retry_after(exc: Exception) -> float | None:
    headers = getattr(getattr(exc, "response", None), "headers", None) or getattr(
        exc, "litellm_response_headers", None
    )
    try:
        value = headers.get("retry-after") if headers else None
        return float(value) if value is not None else None
    except (TypeError, ValueError, AttributeError):
        return None  # an HTTP-date or junk: fall back to our own backoff


class LiteLLMBackbone:
    _open = 0  # live instances in this process; the last to close closes litellm's shared clients

    def __init__(self, cfg: LiteLLMConfig):
        if not cfg.model or cfg.model == MISSING:
            raise ConfigError(f"backbone={cfg.preset or 'litellm'}: backbone.model is required")
        for key, value, least in (("max_retries", cfg.max_retries, 0), ("concurrency", cfg.concurrency, 1)):
            if value < least:
                raise ConfigError(f"backbone={cfg.preset or 'litellm'}: backbone.{key} must be >= {least}")
        if cfg.timeout_s <= 0:
            raise ConfigError(f"backbone={cfg.preset or 'litellm'}: backbone.timeout_s must be > 0")
        self.cfg = cfg
        self.model = cfg.model
        self.supports_tools = cfg.supports_tools
        self._label = cfg.preset or "litellm"
        self._check_key()  # before importing litellm: a missing key fails fast
        self._litellm = _import_litellm()
        self._register_prices()
        self._sem: tuple[Any, asyncio.Semaphore] | None = None
        self._rng = random.Random()
        self._closed = False
        LiteLLMBackbone._open += 1

    def __repr__(self) -> str:
        return f"LiteLLMBackbone(model={self.model!r}, api_base={self.cfg.api_base!r})"

    # ------------------------------------------------------------ keys

    def _check_key(self) -> None:
        cfg = self.cfg
        if not cfg.require_api_key:
            return
        if cfg.api_key_env:
            if not os.environ.get(cfg.api_key_env):
                raise ConfigError(
                    f"backbone={self._label} needs the environment variable {cfg.api_key_env} "
                    f"(model {cfg.model}); export it, or set backbone.api_key_env / backbone.require_api_key=false"
                )
            return
        try:  # no variable named: ask litellm which ones this provider reads
            env = _import_litellm().validate_environment(model=cfg.model, api_base=cfg.api_base)
        except Exception:  # noqa: BLE001 - an unknown provider: let the first call tell
            return
        missing = [k for k in env.get("missing_keys", []) if not (cfg.api_base and k.endswith("_API_BASE"))]
        if missing:
            raise ConfigError(
                f"backbone={self._label} needs the environment variable {' or '.join(missing)} "
                f"(model {cfg.model}); export it, or set backbone.api_key_env / backbone.require_api_key=false"
            )

    def _api_key(self) -> str | None:
        return os.environ.get(self.cfg.api_key_env) if self.cfg.api_key_env else None

    # ------------------------------------------------------------ prices

    def _register_prices(self) -> None:
        cfg, lt = self.cfg, self._litellm
        prices = {}
        for ours, theirs in _PRICE_KEYS.items():
            value = getattr(cfg, ours)
            if value is not None:
                if not (math.isfinite(value) and value >= 0):
                    raise ConfigError(f"backbone={self._label}: backbone.{ours} must be a finite price >= 0 (got {value})")
                prices[theirs] = value / 1e6
        # Every backbone starts from litellm's own entry, so prices one job of a sweep set never leak into the next.
        if self.model not in _MAP_ENTRIES:
            try:
                info = lt.get_model_info(self.model)  # resolves provider prefixes and aliases
                _MAP_ENTRIES[self.model] = copy.deepcopy(lt.model_cost.get(info.get("key")) or dict(info))
            except Exception:  # noqa: BLE001 - not in litellm's map
                _MAP_ENTRIES[self.model] = None
        original = _MAP_ENTRIES[self.model]
        if original is not None:
            if not prices and self.model not in _OVERRIDDEN:
                return  # priced by litellm's map, untouched
            if prices:
                _OVERRIDDEN.add(self.model)
            entry = {**original, **prices}  # given prices override the map's one by one
        else:
            if not prices:
                log.warning("no price known for %s: its cost is counted as 0 (set backbone.input_cost_per_mtok "
                            "and backbone.output_cost_per_mtok to price it)", self.model)
            try:
                provider = lt.get_llm_provider(self.model, api_base=cfg.api_base)[1]
            except Exception:  # noqa: BLE001 - the first call will say what is wrong with the name
                return
            entry = {"input_cost_per_token": 0.0, "output_cost_per_token": 0.0, **prices,
                     "litellm_provider": provider, "mode": "chat"}
        lt.register_model({self.model: entry})

    # ------------------------------------------------------------ cache

    def _cache_path(self, request: dict[str, Any]) -> str | None:
        if not self.cfg.cache_dir:
            return None
        canon = json.dumps(request, sort_keys=True, separators=(",", ":"), ensure_ascii=False, default=str)
        return os.path.join(self.cfg.cache_dir, hashlib.sha256(canon.encode()).hexdigest() + ".json")

    @staticmethod
    def _cache_load(path: str) -> Completion | None:
        try:
            with open(path, encoding="utf-8") as f:
                rec = json.load(f)
            if rec.get("version") != CACHE_VERSION:
                return None
            usage = rec["usage"]
            usage.pop("total_tokens", None)
            return Completion(
                text=rec["text"],
                usage=Usage(**usage),
                retries=rec.get("retries", 0),
                latency_s=rec.get("latency_s", 0.0),
                model=rec.get("model", ""),
                cached_response=True,
                tool_calls=rec.get("tool_calls", []),
            )
        except FileNotFoundError:
            return None
        except (OSError, ValueError, KeyError, TypeError) as err:  # a damaged entry is a miss; it gets rewritten
            log.warning("ignoring unreadable response-cache entry %s: %s", path, err)
            return None

    @staticmethod
    def _cache_store(path: str, completion: Completion) -> None:
        rec = {
            "version": CACHE_VERSION,
            "model": completion.model,
            "text": completion.text,
            "tool_calls": completion.tool_calls,
            "usage": completion.usage.to_dict(),
            "retries": completion.retries,
            "latency_s": completion.latency_s,
            "created": time.time(),
        }
        directory = os.path.dirname(path)
        os.makedirs(directory, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=directory, prefix=".tmp-", suffix=".json")
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as f:
                json.dump(rec, f, ensure_ascii=False)
            os.replace(tmp, path)  # atomic: readers see the old file or the whole new one
        except BaseException:
            os.unlink(tmp)
            raise

    # ------------------------------------------------------------ calls

    def _semaphore(self) -> asyncio.Semaphore:
        # One per event loop: a semaphore is bound to the loop it first waits on, and a
        # backbone may outlive a loop (tests, sequential Hydra jobs).
        loop = asyncio.get_running_loop()
        if self._sem is None or self._sem[0] is not loop:
            self._sem = (loop, asyncio.Semaphore(self.cfg.concurrency))
        return self._sem[1]

    def _backoff(self, attempt: int, retry_after: float | None) -> float:
        cap = self.cfg.backoff_max_s
        delay = min(cap, self.cfg.backoff_base_s * 2**attempt) * self._rng.uniform(0.5, 1.0)
        if retry_after is not None:
            delay = max(delay, min(retry_after, cap))
        return delay

    def _classify(self, exc: BaseException) -> tuple[bool, bool]:
        """(retryable, usage unknown) for a failed attempt."""
        lt = self._litellm
        if isinstance(exc, (asyncio.TimeoutError, lt.Timeout)):
            return True, True
        if isinstance(exc, lt.APIConnectionError):
            return True, False
        status = getattr(exc, "status_code", None)
        if isinstance(status, int):
            if status == 200:  # litellm could not parse a successful reply
                return True, True
            return status in (408, 409, 425, 429) or status >= 500, False
        return isinstance(exc, (lt.APIError, json.JSONDecodeError)), False

    def _cost(self, resp: Any) -> float:
        try:
            cost = (getattr(resp, "_hidden_params", None) or {}).get("response_cost")
            if cost is None:
                cost = self._litellm.completion_cost(completion_response=resp)
            cost = float(cost or 0.0)
            return cost if math.isfinite(cost) and cost > 0 else 0.0
        except Exception:  # noqa: BLE001 - unknown model / provider: cost unknown, not an error
            return 0.0

    async def complete(
        self,
        messages: list[Message],
        *,
        tools: list[dict[str, Any]] | None = None,
        temperature: float | None = None,
        seed: int | None = None,
    ) -> Completion:
        cfg = self.cfg
        temperature = cfg.temperature if temperature is None else temperature
        tools = tools if (tools and cfg.supports_tools) else None
        request: dict[str, Any] = {"model": cfg.model, "messages": messages, "max_tokens": cfg.max_tokens}
        for key, value in (("tools", tools), ("temperature", temperature), ("seed", seed)):
            if value is not None:
                request[key] = value
        key_fields = {"tools": tools, "temperature": temperature, "seed": seed, "extra": cfg.extra}
        cache_path = self._cache_path({**key_fields, "model": cfg.model, "messages": messages, "max_tokens": cfg.max_tokens})
        if cache_path and (hit := self._cache_load(cache_path)) is not None:
            return hit

        # Held across retries and their backoff too: a rate-limited provider never sees more
        # than `concurrency` calls from us at once.
        async with self._semaphore():
            completion = await self._call(request)
        if cache_path:
            try:
                self._cache_store(cache_path, completion)
            except OSError as err:  # the call succeeded and was paid for: a cache failure must not lose it
                log.warning("could not write the response cache %s: %s", cache_path, err)
        return completion

    async def _call(self, request: dict[str, Any]) -> Completion:
        cfg = self.cfg
        kwargs: dict[str, Any] = {
            **cfg.extra,
            **request,
            "timeout": cfg.timeout_s,
            "num_retries": 0,  # litellm's retries off: ours are the only ones, and they are counted
            "max_retries": 0,  # ... and the OpenAI SDK's underneath it
            "drop_params": True,  # e.g. seed for a provider without one: dropped, not an error
        }
        if cfg.api_base:
            kwargs["api_base"] = cfg.api_base
        key = self._api_key()
        if key:
            kwargs["api_key"] = key

        usage = Usage()
        retries = 0
        start = time.monotonic()
        error = ""
        for attempt in range(cfg.max_retries + 1):
            retry_after = None
            try:
                # litellm's timeout bounds each socket read; wait_for bounds the whole attempt.
                resp = await asyncio.wait_for(self._litellm.acompletion(**kwargs), cfg.timeout_s)
            except Exception as exc:  # noqa: BLE001 - classified below; nothing escapes unscrubbed
                retryable, unknown = self._classify(exc)
                if unknown:
                    usage = usage + Usage(complete=False)
                retry_after = _retry_after(exc)
                if isinstance(exc, asyncio.TimeoutError):
                    error = f"timeout after {cfg.timeout_s:g} s"
                else:
                    error = _scrub(str(exc), key)
                    if type(exc).__name__ not in error:
                        error = f"{type(exc).__name__}: {error}"
            else:
                attempt_usage = normalise_usage(getattr(resp, "usage", None))
                attempt_usage.cost = self._cost(resp) if attempt_usage.complete else 0.0
                raw = attempt_usage.raw
                usage = usage + attempt_usage
                choices = getattr(resp, "choices", None) or []
                message = getattr(choices[0], "message", None) if choices else None
                if message is not None:
                    usage.raw = raw
                    finish_reason = getattr(choices[0], "finish_reason", None) or ""
                    if finish_reason == "length":
                        log.info("%s: reply cut at max_tokens=%d", cfg.model, cfg.max_tokens)
                    return Completion(
                        finish_reason=finish_reason,
                        text=message.content if isinstance(message.content, str) else "",
                        usage=usage,
                        retries=retries,
                        latency_s=time.monotonic() - start,
                        model=getattr(resp, "model", None) or cfg.model,
                        tool_calls=_tool_calls(message),
                    )
                retryable, error = True, "malformed reply: no choices"
            if not retryable or attempt == cfg.max_retries:
                break
            retries += 1
            delay = self._backoff(attempt, retry_after)
            log.debug("%s: attempt %d failed (%s); retrying in %.2f s", cfg.model, attempt + 1, error, delay)
            await asyncio.sleep(delay)
        raise BackboneError(
            f"backbone={self._label} ({cfg.model}) failed after {retries + 1} attempt(s): {error}", usage, retries
        )

    async def aclose(self) -> None:
        if self._closed:
            return
        self._closed = True
        LiteLLMBackbone._open -= 1
        if LiteLLMBackbone._open == 0:
            # litellm caches its HTTP clients process-wide; close them with the last user so
            # the event loop does not end with open sockets ("Unclosed client session"), and
            # forget them, so a later run on the same loop (a notebook's) gets fresh ones.
            try:
                from litellm.llms.custom_httpx.async_client_cleanup import close_litellm_async_clients

                await close_litellm_async_clients()
                self._litellm.in_memory_llm_clients_cache.flush_cache()
            except Exception:  # noqa: BLE001 - an internal litellm helper; cleanup is best effort
                pass


@register("backbone", "litellm", config=LiteLLMConfig)
def factory(cfg: LiteLLMConfig) -> LiteLLMBackbone:
    return LiteLLMBackbone(cfg)
