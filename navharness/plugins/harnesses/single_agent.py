"""harness=single_agent: the paper's baseline, one tool-calling agent with native context management.

One agent sees the instruction and the camera, and calls move_forward(n), turn_left(n),
turn_right(n) and stop(): through the provider's tool calling, or as a JSON reply where the
backbone has none. Each tool result carries the execution record and is followed by the new
view. No goal, verify or memory agents.

Context management comes from `memory=`, as a coding agent's own would:
- `none`: the whole conversation;
- `truncate`: the oldest turns are dropped past `keep_last` turns or the estimated
  `token_budget`; with `compact: true` they are summarised by the same model instead
  (a "compaction" call), as coding agents do. A turn (the assistant's tool calls, their
  results and the view that follows) is never split.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any

from navharness.calls import ask
from navharness.context import load_prompt
from navharness.harness import EpisodeContext, HarnessResult
from navharness.images import FrameArchive
from navharness.parsing import ReplyError, parse_json_object
from navharness.registry import ConfigError, register
from navharness.types import Action

TOOL_ACTIONS = {"move_forward": Action.FORWARD, "turn_left": Action.LEFT, "turn_right": Action.RIGHT, "stop": Action.STOP}


def _tool(name: str, description: str, counted: bool) -> dict[str, Any]:
    params = {"type": "object", "properties": {}, "required": []}
    if counted:
        params = {"type": "object", "properties": {"n": {"type": "integer", "minimum": 1}}, "required": ["n"]}
    return {"type": "function", "function": {"name": name, "description": description, "parameters": params}}


TOOLS = [
    _tool("move_forward", "Move forward n steps of 0.25 m.", True),
    _tool("turn_left", "Turn left n times by the turn step.", True),
    _tool("turn_right", "Turn right n times by the turn step.", True),
    _tool("stop", "End the episode at the current position.", False),
]


@dataclass
class SingleAgentConfig:
    name: str = "single_agent"
    tool_mode: str = "auto"  # auto | tools | json; auto = tools where the backbone supports them
    max_reply_retries: int = 2
    max_batch: int = 20  # primitives per reply, over all its tool calls
    temperature: float | None = None
    jpeg_quality: int = 85


@dataclass
class ToolCall:
    id: str
    tool: str
    n: int
    actions: list[Action] = field(default_factory=list)


@dataclass
class Turn:
    messages: list[dict[str, Any]]
    text: str  # its content as plain text, for compaction
    images: int


@register("harness", "single_agent", config=SingleAgentConfig)
class SingleAgent:
    def __init__(self, cfg: SingleAgentConfig):
        if cfg.tool_mode not in ("auto", "tools", "json"):
            raise ConfigError(f"harness=single_agent: tool_mode must be auto, tools or json, not {cfg.tool_mode!r}")
        self.cfg = cfg

    def check(self, memory, verifier) -> None:
        if memory.cfg.name not in ("none", "truncate"):
            raise ConfigError(f"harness=single_agent manages its own context: use memory=none or memory=truncate, not memory={memory.cfg.name}")

    async def run(self, ctx: EpisodeContext) -> HarnessResult:
        env, recorder = ctx.env, ctx.recorder
        use_tools = self.cfg.tool_mode == "tools" or (self.cfg.tool_mode == "auto" and getattr(ctx.backbone, "supports_tools", False))
        frames = ctx.frames = FrameArchive(self.cfg.jpeg_quality)
        env.jpeg_quality = self.cfg.jpeg_quality  # encode on the env thread
        first = frames.add(await env.reset())
        system = load_prompt("system", instruction=ctx.episode.instruction, turn_degrees=f"{env.turn_degrees:g}",
                             move_budget=env.move_budget)
        system += "\n\n" + load_prompt("single_agent", turn_degrees=f"{env.turn_degrees:g}", max_batch=self.cfg.max_batch)
        if not use_tools:
            system += "\n" + load_prompt("single_agent_json")
        head = [{"role": "system", "content": system},
                {"role": "user", "content": [{"type": "text", "text": f"Start. Current view, frame {first}:"},
                                             {"type": "image_url", "image_url": {"url": frames.data_url(first)}}]}]
        context = ContextWindow(ctx.memory.cfg)
        end, t = "max_interactions", 0
        while t < ctx.max_interactions:
            if context.over_budget():
                await context.compact(ctx, self.cfg.max_reply_retries, t)
            calls = await ask(ctx.backbone, recorder, "agent", head + context.messages(), self._reader(use_tools),
                              max_reply_retries=self.cfg.max_reply_retries, tools=TOOLS if use_tools else None,
                              temperature=self.cfg.temperature, t=t)
            recorder.decision(t)
            t += 1
            turn, terminated, stopped = await self._execute(calls or [], use_tools, env, frames)
            context.add(turn)
            if terminated:
                end = "stop" if stopped else "budget"
                break
        return HarnessResult(decisions=len(recorder.decisions), stopped=end == "stop", end_reason=end)

    def _reader(self, use_tools: bool):
        def read(completion) -> list[ToolCall]:
            if use_tools and completion.tool_calls:
                raw = []
                for i, tc in enumerate(completion.tool_calls):
                    fn = tc.get("function", {})
                    try:
                        args = json.loads(fn.get("arguments") or "{}")
                    except json.JSONDecodeError:
                        raise ReplyError(f"the arguments of {fn.get('name')!r} are not JSON") from None
                    raw.append((tc.get("id") or f"call_{i}", fn.get("name"), args.get("n", 1) if isinstance(args, dict) else None))
            else:
                items = parse_json_object(completion.text).get("calls")
                if not isinstance(items, list) or not items:
                    raise ReplyError('call at least one tool' + ('' if use_tools else ': "calls" must be a non-empty list'))
                raw = [(f"call_{i}", it.get("tool"), it.get("n", 1)) if isinstance(it, dict) else (f"call_{i}", None, None)
                       for i, it in enumerate(items)]
            return self._calls(raw)
        return read

    def _calls(self, raw) -> list[ToolCall]:
        """Validated calls in order: nothing after stop(); movements capped at max_batch in all."""
        calls, room = [], self.cfg.max_batch
        for call_id, name, n in raw:
            if name not in TOOL_ACTIONS:
                raise ReplyError(f"unknown tool {str(name)[:40]!r}; tools: {', '.join(TOOL_ACTIONS)}")
            if name == "stop":
                calls.append(ToolCall(call_id, name, 0, [Action.STOP]))
                break
            if isinstance(n, bool) or not isinstance(n, int) or n < 1:
                raise ReplyError(f"{name} needs a positive integer n")
            if room > 0:
                calls.append(ToolCall(call_id, name, n, [TOOL_ACTIONS[name]] * min(n, room)))
                room -= min(n, room)
        return calls

    async def _execute(self, calls: list[ToolCall], use_tools: bool, env, frames: FrameArchive):
        results, terminated, stopped, obs = [], False, False, None
        for call in calls:
            if terminated:
                results.append((call, "not executed: the episode has ended"))
                continue
            obs, record = await env.step(call.actions)
            terminated, stopped = record.terminated, record.stopped
            cut = call.tool != "stop" and len(call.actions) < call.n
            results.append((call, record.describe() + (f" (cut to {len(call.actions)})" if cut else "")))
        frame = frames.add(obs) if obs is not None else len(frames) - 1  # no movement: same view
        return self._turn(calls, results, use_tools, frames, frame), terminated, stopped

    def _turn(self, calls, results, use_tools, frames, frame) -> Turn:
        view = [{"type": "text", "text": f"View after your actions, frame {frame}:"},
                {"type": "image_url", "image_url": {"url": frames.data_url(frame)}}]
        summary = "\n".join(f"{c.tool}({c.n if c.tool != 'stop' else ''}): {note}" for c, note in results) or "no usable tool call: nothing executed"
        if use_tools and calls:
            messages = [{"role": "assistant", "content": None, "tool_calls": [
                {"id": c.id, "type": "function", "function": {"name": c.tool, "arguments": json.dumps({"n": c.n} if c.tool != "stop" else {})}}
                for c in calls]}]
            messages += [{"role": "tool", "tool_call_id": c.id, "content": note} for c, note in results]
            messages.append({"role": "user", "content": view})
        else:
            asked = json.dumps({"calls": [{"tool": c.tool, "n": c.n} for c in calls]})
            messages = [{"role": "assistant", "content": asked},
                        {"role": "user", "content": [{"type": "text", "text": "Results:\n" + summary}] + view}]
        return Turn(messages, f"actions: {summary}", images=1)


class ContextWindow:
    """The turns the agent sees next: all of them, the newest ones, or a summary plus the newest."""

    def __init__(self, memory_cfg):
        self.keep_last = getattr(memory_cfg, "keep_last", None)
        self.token_budget = getattr(memory_cfg, "token_budget", None)
        self.compacting = bool(getattr(memory_cfg, "compact", False))
        self.chars_per_token = getattr(memory_cfg, "chars_per_token", 4.0)
        self.tokens_per_image = getattr(memory_cfg, "tokens_per_image", 765)
        self.turns: list[Turn] = []  # turns not summarised (with truncation: all of them)
        self.summary = ""

    def add(self, turn: Turn) -> None:
        self.turns.append(turn)

    def estimate(self, turn: Turn) -> int:
        chars = sum(len(p.get("text", "")) if isinstance(p, dict) else 0
                    for m in turn.messages for p in (m["content"] if isinstance(m.get("content"), list) else [{"text": m.get("content") or ""}]))
        return int(chars / self.chars_per_token) + self.tokens_per_image * turn.images

    def visible(self) -> list[Turn]:
        """The newest turns within keep_last and token_budget (the newest turn always stays)."""
        turns = self.turns if self.keep_last is None else self.turns[-self.keep_last:]
        if self.token_budget is None:
            return turns
        kept, used = [], 0
        for turn in reversed(turns):
            cost = self.estimate(turn)
            if kept and used + cost > self.token_budget:
                break
            kept.append(turn)
            used += cost
        return kept[::-1]

    def over_budget(self) -> bool:
        return self.compacting and len(self.visible()) < len(self.turns)

    def messages(self) -> list[dict[str, Any]]:
        out = []
        if self.summary:
            out.append({"role": "user", "content": f"Summary of the earlier steps (compacted):\n{self.summary}"})
        for turn in self.visible():
            out += turn.messages
        return out

    async def compact(self, ctx: EpisodeContext, max_reply_retries: int, t: int) -> None:
        """Summarise the turns that no longer fit, with the same model; keep the rest verbatim."""
        keep = self.visible()
        old = self.turns[: len(self.turns) - len(keep)]
        text = "\n".join(turn.text for turn in old)
        messages = [{"role": "system", "content": load_prompt("compaction")},
                    {"role": "user", "content": f"Instruction: {ctx.episode.instruction}\n\nEarlier summary:\n{self.summary or '(none)'}\n\nSteps to summarise:\n{text}"}]

        def read(completion) -> str:
            summary = parse_json_object(completion.text).get("summary")
            if not isinstance(summary, str) or not summary.strip():
                raise ReplyError('"summary" must be a non-empty string')
            return summary[:4000]

        summary = await ask(ctx.backbone, ctx.recorder, "compaction", messages, read, max_reply_retries=max_reply_retries, t=t)
        self.summary = summary or (self.summary + "\n" + text)[-4000:]  # fallback: the raw record, bounded
        self.turns = keep
        ctx.recorder.event("compression", t=t, turns_replaced=len(old))
