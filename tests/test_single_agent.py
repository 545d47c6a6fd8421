"""The single tool-calling agent baseline: tools, JSON mode, truncation and compaction rules."""

from __future__ import annotations

import json

import pytest

from navharness import registry
from navharness.backbone import Completion
from navharness.harness import AsyncEpisodeEnv, EpisodeContext
from navharness.plugins.harnesses.single_agent import SingleAgent, SingleAgentConfig
from navharness.recorder import EpisodeRecorder
from navharness.registry import ConfigError
from navharness.types import Action
from navharness.usage import Usage

from fakes import LineEnv, LineEnvConfig, LineEpisode


class ToolBackbone:
    """Replies with tool calls (or JSON text) from a list; records every request."""

    def __init__(self, replies, supports_tools=True):
        self.replies, self.supports_tools, self.model = list(replies), supports_tools, "tool-test"
        self.requests = []

    async def complete(self, messages, *, tools=None, temperature=None, seed=None):
        self.requests.append((messages, tools))
        reply = self.replies.pop(0) if len(self.replies) > 1 else self.replies[0]
        if callable(reply):
            reply = reply(messages)
        if isinstance(reply, list):  # tool calls
            calls = [{"id": f"c{i}", "type": "function", "function": {"name": n, "arguments": json.dumps(a)}}
                     for i, (n, a) in enumerate(reply)]
            return Completion(text="", usage=Usage(input_tokens=100, output_tokens=10), tool_calls=calls)
        return Completion(text=reply, usage=Usage(input_tokens=100, output_tokens=10))

    async def aclose(self):
        pass


async def run_single(backbone, memory=None, max_interactions=10, **cfg):
    env_cfg = LineEnvConfig()
    episode = LineEnv(env_cfg).episodes()[0]
    env = LineEpisode(episode, env_cfg)
    recorder = EpisodeRecorder("0", "a")
    memory = registry.build("memory", memory or {"name": "none"})
    harness = SingleAgent(SingleAgentConfig(**cfg))
    harness.check(memory, None)
    ctx = EpisodeContext(episode, AsyncEpisodeEnv(env, None), backbone, recorder, max_interactions, 0, memory=memory)
    return await harness.run(ctx), env, recorder


def roles(messages):
    return [m["role"] for m in messages]


async def test_tool_calls_execute_in_order_and_stop_ends():
    backbone = ToolBackbone([[("move_forward", {"n": 10}), ("turn_left", {"n": 2})], [("move_forward", {"n": 10}), ("stop", {}), ("move_forward", {"n": 3})]])
    result, env, recorder = await run_single(backbone)
    assert env.steps_log == [[Action.FORWARD] * 10, [Action.LEFT] * 2, [Action.FORWARD] * 10, [Action.STOP]]
    assert result.stopped and result.decisions == 2
    second, tools = backbone.requests[1]
    assert tools is not None and [t["function"]["name"] for t in tools] == ["move_forward", "turn_left", "turn_right", "stop"]
    assert roles(second) == ["system", "user", "assistant", "tool", "tool", "user"]  # results, then the new view
    assert second[-1]["content"][-1]["type"] == "image_url"


async def test_json_mode_when_backbone_has_no_tools():
    reply = json.dumps({"reasoning": "go", "calls": [{"tool": "move_forward", "n": 20}, {"tool": "stop"}]})
    backbone = ToolBackbone([reply], supports_tools=False)
    result, env, _ = await run_single(backbone)
    assert backbone.requests[0][1] is None and '"calls"' in backbone.requests[0][0][0]["content"]
    assert env.evaluate()["sr"] == 1.0 and result.stopped


async def test_unknown_tool_is_rejected_and_retried():
    backbone = ToolBackbone([[("teleport", {"n": 1})], [("stop", {})]])
    result, env, recorder = await run_single(backbone)
    assert "unknown tool 'teleport'" in recorder.calls[0]["error"] and recorder.calls[1]["error"] is None
    assert env.steps_log == [[Action.STOP]]


async def test_batch_is_capped():
    backbone = ToolBackbone([[("move_forward", {"n": 10_000})], [("stop", {})]])
    _, env, _ = await run_single(backbone, max_batch=7)
    assert env.steps_log[0] == [Action.FORWARD] * 7


def seen_frames(messages):
    return [p["text"] for m in messages if isinstance(m.get("content"), list) for p in m["content"]
            if p["type"] == "text" and "frame" in p["text"]]


async def test_truncation_drops_whole_oldest_turns():
    backbone = ToolBackbone([[("turn_left", {"n": 1}), ("turn_right", {"n": 1})]])
    await run_single(backbone, memory={"name": "truncate", "keep_last": 2}, max_interactions=5)
    last, _ = backbone.requests[-1]
    assert roles(last) == ["system", "user"] + ["assistant", "tool", "tool", "user"] * 2  # pairs never split
    assert seen_frames(last) == ["Start. Current view, frame 0:", "View after your actions, frame 3:", "View after your actions, frame 4:"]


async def test_token_budget_truncation_keeps_the_newest_turn():
    backbone = ToolBackbone([[("turn_left", {"n": 1})]])
    await run_single(backbone, memory={"name": "truncate", "keep_last": None, "token_budget": 10}, max_interactions=4)
    last, _ = backbone.requests[-1]
    assert roles(last) == ["system", "user", "assistant", "tool", "user"]


async def test_compaction_summarises_the_dropped_turns_with_the_same_model():
    def reply(messages):
        if "context compactor" in messages[0]["content"]:
            return json.dumps({"summary": "SUMMARY: turned left three times"})
        return [("turn_left", {"n": 1})]
    backbone = ToolBackbone([reply])
    _, _, recorder = await run_single(backbone, memory={"name": "truncate", "keep_last": 2, "compact": True}, max_interactions=5)
    compactions = [m for m, _ in backbone.requests if "context compactor" in m[0]["content"]]
    assert len(compactions) == 2  # before decisions 3 and 4
    assert "Earlier summary:\n(none)" in compactions[0][1]["content"] and "SUMMARY" in compactions[1][1]["content"]
    last, _ = backbone.requests[-1]
    assert "Summary of the earlier steps (compacted):\nSUMMARY" in last[2]["content"]
    assert roles(last) == ["system", "user", "user"] + ["assistant", "tool", "user"] * 2
    assert [c["role"] for c in recorder.calls].count("compaction") == 2
    assert sum(1 for e in recorder.trace if e["kind"] == "compression") == 2


def test_single_agent_refuses_goal_memory():
    with pytest.raises(ConfigError, match="memory=none or memory=truncate"):
        SingleAgent(SingleAgentConfig()).check(registry.build("memory", {"name": "goal"}), None)
