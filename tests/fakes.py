"""Small stand-ins for tests: a corridor environment with exact, hand-checkable geometry."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from navharness.metrics import vlnce_metrics
from navharness.registry import register
from navharness.types import Action, Episode, ExecutionRecord, Observation, Pose


@dataclass
class LineEnvConfig:
    name: str = "line"
    episodes: int = 3
    goal_x: float = 5.0
    wall_x: float = 100.0  # FORWARD beyond this is blocked
    move_budget: int = 500
    fail_episode: str = ""  # an episode id whose reset raises


class LineEpisode:
    """The agent walks along +x from 0; the goal is at goal_x; frames are 8x8 and change with x."""

    turn_degrees = 15.0
    forward_meters = 0.25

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
        self.x, self.heading, self.moves, self.stopped = 0.0, 0.0, 0, False
        self.positions = [(0.0, 0.0, 0.0)]
        return self._obs()

    def step(self, actions):
        self.steps_log.append(list(actions))
        executed, collisions, reason = [], [], ""
        for a in actions:
            if self.stopped or self.moves >= self.move_budget:
                break
            executed.append(a)
            if a is Action.STOP:
                self.stopped = True
                break
            self.moves += 1
            if a is Action.FORWARD:
                if self.x + 0.25 > self.cfg.wall_x:
                    collisions.append(len(executed) - 1)
                else:
                    self.x += 0.25
            self.positions.append((self.x, 0.0, 0.0))
        if self.moves >= self.move_budget and not self.stopped:
            reason = "movement budget exhausted"
        record = ExecutionRecord(list(actions), executed, collisions, self.moves, self.move_budget - self.moves,
                                 stopped=self.stopped, terminated=self.stopped or self.moves >= self.move_budget,
                                 reason=reason)
        return self._obs(), record

    def pose(self) -> Pose:
        return Pose((self.x, 0.0, 0.0), self.heading)

    def poses(self):
        return [Pose(p, 0.0) for p in self.positions]

    def oracle_action(self):
        return Action.FORWARD if self.x < self.cfg.goal_x else Action.STOP

    def evaluate(self):
        return vlnce_metrics(self.positions, self.stopped, lambda p: abs(self.cfg.goal_x - p[0]),
                             [(0.0, 0, 0), (self.cfg.goal_x, 0, 0)])

    def close(self):
        pass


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
