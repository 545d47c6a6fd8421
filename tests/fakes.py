"""Small stand-ins for tests: a corridor environment with exact, hand-checkable geometry."""

from __future__ import annotations

from dataclasses import dataclass

import base64
import json

import cv2
import numpy as np

from navharness.backbone import Completion
from navharness.env import MoveCounter, execute_batch
from navharness.metrics import vlnce_metrics
from navharness.registry import register
from navharness.types import Action, Episode, Observation, Pose
from navharness.usage import Usage


@dataclass
class LineEnvConfig:
    name: str = "line"
    episodes: int = 3
    goal_x: float = 5.0
    wall_x: float = 100.0  # FORWARD beyond this is blocked
    move_budget: int = 500
    fail_episode: str = ""  # an episode id whose reset raises
    fail_evaluate: str = ""  # an episode id whose evaluate raises


class LineEpisode:
    """The agent walks along +x from 0; the goal is at goal_x; frames are 8x8 and change with x."""

    turn_degrees = 15.0
    forward_meters = 0.25
    closed: list[str] = []  # ids of every episode closed in this process, in order

    def __init__(self, episode: Episode, cfg: LineEnvConfig):
        self.episode, self.cfg = episode, cfg
        self.move_budget = cfg.move_budget
        self.steps_log: list[list[Action]] = []  # every batch as received

    def _obs(self) -> Observation:
        rgb = np.full((8, 8, 3), int(self.x * 20) % 256, dtype=np.uint8)
        return Observation(rgb)

    def reset(self) -> Observation:
        if self.episode.episode_id == self.cfg.fail_episode:
            raise RuntimeError("scene failed to load")
        self.x, self.heading = 0.0, 0.0
        self.counter = MoveCounter(self.move_budget)
        self.positions = [(0.0, 0.0, 0.0)]
        return self._obs()

    def step(self, actions):
        self.steps_log.append(list(actions))
        return self._obs(), execute_batch(actions, self.counter, self._move)

    def _move(self, action) -> bool:
        blocked = action is Action.FORWARD and self.x + 0.25 > self.cfg.wall_x
        if action is Action.FORWARD and not blocked:
            self.x += 0.25
        self.positions.append((self.x, 0.0, 0.0))
        return blocked

    def pose(self) -> Pose:
        return Pose((self.x, 0.0, 0.0), self.heading)

    def poses(self):
        return [Pose(p, 0.0) for p in self.positions]

    def oracle_action(self):
        return Action.FORWARD if self.x < self.cfg.goal_x else Action.STOP

    def evaluate(self):
        if self.episode.episode_id == self.cfg.fail_evaluate:
            raise RuntimeError("evaluator lost the path")
        return vlnce_metrics(self.positions, self.counter.stopped, lambda p: abs(self.cfg.goal_x - p[0]),
                             [(0.0, 0, 0), (self.cfg.goal_x, 0, 0)])

    def close(self):
        LineEpisode.closed.append(self.episode.episode_id)


@register("env", "line", config=LineEnvConfig)
class LineEnv:
    def __init__(self, cfg: LineEnvConfig):
        self.cfg = cfg
        self.opened: list[LineEpisode] = []

    def episodes(self):
        return [Episode(str(i), "line", f"Walk forward {self.cfg.goal_x:g} metres and stop.", [0, 0, 0], [0, 0, 0, 1],
                        [[0, 0, 0], [self.cfg.goal_x, 0, 0]], [{"position": [self.cfg.goal_x, 0, 0], "radius": 3.0}])
                for i in range(self.cfg.episodes)]

    def open(self, episode):
        env = LineEpisode(episode, self.cfg)
        self.opened.append(env)
        return env

    def close(self):
        pass


@dataclass
class EchoConfig:
    name: str = "echo_test"


class EchoBackbone:
    """Deterministic: the reply describes the request; with tools it calls the first one."""

    model = "echo_test"

    async def complete(self, messages, *, tools=None, temperature=None, seed=None):
        last = messages[-1]["content"]
        parts = last if isinstance(last, list) else [{"type": "text", "text": last}]
        text = " ".join(p.get("text", "") for p in parts if p.get("type") == "text")
        images = sum(p.get("type") == "image_url" for m in messages for p in (m["content"] if isinstance(m["content"], list) else []))
        reply = json.dumps({"n_messages": len(messages), "images": images, "last": text[:40], "temperature": temperature, "seed": seed})
        calls = []
        if tools:
            name = tools[0]["function"]["name"]
            calls = [{"id": "call_0", "type": "function", "function": {"name": name, "arguments": json.dumps({"n": len(messages)})}}]
        return Completion(text=reply, usage=Usage(), model=self.model, tool_calls=calls)

    async def aclose(self):
        pass


register("backbone", "echo_test", config=EchoConfig)(lambda cfg: EchoBackbone())


def jpeg_url(w: int = 640, h: int = 480, seed: int = 0, noise: bool = True) -> str:
    """A JPEG data URL: noise (large, ~0.5 MB at 640x480) or a camera-like frame (~30 KB)."""
    rng = np.random.default_rng(seed)
    if noise:
        img = rng.integers(0, 255, (h, w, 3), dtype=np.uint8)
    else:
        img = np.repeat(np.linspace(40, 220, w, dtype=np.uint8)[None, :, None], h, 0).repeat(3, 2)
        for _ in range(6):
            x, y = rng.integers(0, w - 60), rng.integers(0, h - 60)
            img[y : y + 60, x : x + 60] = rng.integers(0, 255, 3)
    ok, buf = cv2.imencode(".jpg", img)
    assert ok
    return "data:image/jpeg;base64," + base64.b64encode(buf.tobytes()).decode()
