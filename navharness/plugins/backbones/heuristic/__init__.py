"""backbone=heuristic: an offline, deterministic, rule-based stand-in for a VLM.

It answers every agent's request (Goal, Visuomotor, Verify, Memory; the single agent's JSON
calls and its compaction) from the request alone: the instruction and the history text in
the messages, and the attached camera images, read with OpenCV. It keeps no state between
calls: what it needs from the past it reads back from the history, where its own earlier
replies (goal texts, notes, memory summaries) come back as they would for a VLM.

How it works: the instruction is parsed into steps (turn, go through a doorway into a room,
walk up to a landmark, stop); the Goal Agent hands them out one at a time as "Step i of n"
goal texts; the Visuomotor Agent finds the step's target in the current view (the colour of
the named room at the horizon, a doorway's jambs where its wall meets the floor, a landmark
by its colour signature) and walks there with the floor ahead kept clear; the Verify Agent
checks the outcome on the new view; the Memory Agent keeps the list of steps done.

Modules: appearance (what rooms and landmarks look like), instructions (the instruction
grammar), vision (one image: walls, depth, free floor, landmarks), doorways (where a gap in
the walls is), requests (one request: role, history, images), goals (goal texts and
progress), moves (turning, walking, getting unstuck), steps (the Visuomotor decision per
kind of step), verdicts (the Verify decision), roles (one reply per role).
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from typing import Any

from navharness.backbone import Completion
from navharness.context import count_images, count_text_chars
from navharness.plugins.backbones.heuristic.requests import read_request
from navharness.plugins.backbones.heuristic.roles import reply
from navharness.plugins.backbones.heuristic.vision import Camera
from navharness.registry import register
from navharness.usage import Usage


@dataclass
class HeuristicConfig:
    name: str = "heuristic"
    model: str = "heuristic"
    hfov: float = 90.0  # the camera's horizontal field of view, degrees (it cannot be read from an image)
    camera_height: float = 1.25  # metres above the floor, for distances from the image
    tokens_per_image: int = 425  # usage estimate: input tokens per attached image
    chars_per_token: float = 4.0  # usage estimate: characters per text token


class HeuristicBackbone:
    supports_tools = False  # single_agent uses its JSON mode

    def __init__(self, cfg: HeuristicConfig | None = None):
        self.cfg = cfg or HeuristicConfig()
        self.model = self.cfg.model
        self.camera = Camera(self.cfg.hfov, self.cfg.camera_height)

    async def complete(self, messages: list[dict[str, Any]], *, tools=None, temperature=None, seed=None) -> Completion:
        started = time.perf_counter()
        text = json.dumps(reply(read_request(messages), self.camera))
        usage = Usage(
            input_tokens=int(count_text_chars(messages) / self.cfg.chars_per_token) + self.cfg.tokens_per_image * count_images(messages),
            output_tokens=int(len(text) / self.cfg.chars_per_token) + 1,
            complete=True,
        )
        return Completion(text=text, usage=usage, latency_s=time.perf_counter() - started, model=self.model,
                          finish_reason="stop")

    async def aclose(self) -> None:
        pass


@register("backbone", "heuristic", config=HeuristicConfig)
def factory(cfg: HeuristicConfig) -> HeuristicBackbone:
    return HeuristicBackbone(cfg)


__all__ = ["HeuristicBackbone", "HeuristicConfig", "factory"]
