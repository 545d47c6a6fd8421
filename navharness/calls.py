"""The one path every model call takes, whatever the harness.

`ask` records each attempt (calls.jsonl and the trace), retries a malformed reply a bounded
number of times while telling the model what was wrong, and returns None after the last
failure, so a harness falls back instead of crashing the run.
"""

from __future__ import annotations

import time
from typing import Any, Callable

from navharness.backbone import Backbone, BackboneError, Completion
from navharness.context import count_images, count_text_chars
from navharness.parsing import ReplyError
from navharness.recorder import EpisodeRecorder


async def ask(
    backbone: Backbone,
    recorder: EpisodeRecorder,
    role: str,
    messages: list[dict[str, Any]],
    read: Callable[[Completion], Any],
    *,
    max_reply_retries: int,
    tools: list[dict[str, Any]] | None = None,
    temperature: float | None = None,
    sample: int = 0,
    **context: Any,  # t, goal, feedback, memory, frames: stored with the trace
) -> Any:
    messages = list(messages)
    for attempt in range(max_reply_retries + 1):
        started = time.perf_counter()
        record = dict(role=role, attempt=attempt, sample=sample, images=count_images(messages),
                      text_chars=count_text_chars(messages), **context)
        try:
            completion = await backbone.complete(messages, tools=tools, temperature=temperature)
        except BackboneError as err:
            recorder.call(**record, usage=err.usage, retries=err.retries, latency_s=time.perf_counter() - started,
                          error=f"backbone: {err}", reply="", parsed=None)
            return None
        try:
            parsed, error = read(completion), None
        except ReplyError as err:
            parsed, error = None, str(err)
        recorder.call(**record, usage=completion.usage, retries=completion.retries, replayed=completion.cached_response,
                      finish_reason=completion.finish_reason,
                      latency_s=completion.latency_s or time.perf_counter() - started,
                      error=f"reply: {error}" if error else None, reply=completion.text, parsed=parsed)
        if error is None:
            return parsed
        messages += [
            {"role": "assistant", "content": (completion.text or "(no text)")[:2000]},
            {"role": "user", "content": f"Your reply could not be used: {error}. Reply again as instructed."},
        ]
    return None
