"""Model-free baselines: harness=oracle | random | forward.

They bound what the environment allows: the oracle follows the geodesic shortest path (the
upper bound), random and forward are the chance levels. None of them calls a model; each batch
sent to the environment counts as one external decision.
"""

from __future__ import annotations

import random
from dataclasses import dataclass

from navharness.harness import EpisodeContext, HarnessResult
from navharness.registry import register
from navharness.types import Action


async def _send(ctx: EpisodeContext, batch: list[Action], t: int):
    obs, record = await ctx.env.step(batch)
    if ctx.recorder is not None:
        ctx.recorder.decision(t)
    return obs, record


def _end(record, decisions: int) -> HarnessResult:
    reason = "stop" if record.stopped else "budget" if record.terminated else "max_interactions"
    return HarnessResult(decisions=decisions, stopped=record.stopped, end_reason=reason)


@dataclass
class OracleConfig:
    name: str = "oracle"


@register("harness", "oracle", config=OracleConfig)
class OracleHarness:
    """Asks the environment for the next shortest-path primitive until it says STOP."""

    def __init__(self, cfg: OracleConfig):
        self.cfg = cfg

    async def run(self, ctx: EpisodeContext) -> HarnessResult:
        await ctx.env.reset()
        t, record = 0, None
        while True:  # the movement budget ends the episode, not the interaction bound
            action = await ctx.env.oracle_action()
            _, record = await _send(ctx, [action], t)
            t += 1
            if record.terminated:
                return _end(record, t)


@dataclass
class RandomConfig:
    name: str = "random"
    stop_prob: float = 0.05  # chance that a primitive is STOP
    forward_prob: float = 0.5  # chance of FORWARD otherwise; LEFT and RIGHT share the rest
    batch: int = 4  # primitives per step() call


@register("harness", "random", config=RandomConfig)
class RandomHarness:
    """Uniformly random primitives, seeded per episode by ctx.seed."""

    def __init__(self, cfg: RandomConfig):
        self.cfg = cfg

    def _primitive(self, rng: random.Random) -> Action:
        if rng.random() < self.cfg.stop_prob:
            return Action.STOP
        if rng.random() < self.cfg.forward_prob:
            return Action.FORWARD
        return Action.LEFT if rng.random() < 0.5 else Action.RIGHT

    async def run(self, ctx: EpisodeContext) -> HarnessResult:
        rng = random.Random(ctx.seed)
        await ctx.env.reset()
        t, record = 0, None
        while t < ctx.max_interactions or ctx.max_interactions <= 0:
            _, record = await _send(ctx, [self._primitive(rng) for _ in range(max(1, self.cfg.batch))], t)
            t += 1
            if record.terminated:
                return _end(record, t)
        return HarnessResult(decisions=t, stopped=False, end_reason="max_interactions")


@dataclass
class ForwardConfig:
    name: str = "forward"
    steps: int = 40  # FORWARDs before stopping (10 m at 0.25 m)
    stop_on_collision: bool = True  # stop at the first blocked step instead of pushing on


@register("harness", "forward", config=ForwardConfig)
class ForwardHarness:
    """Walks straight ahead from the start pose, then stops."""

    def __init__(self, cfg: ForwardConfig):
        self.cfg = cfg

    async def run(self, ctx: EpisodeContext) -> HarnessResult:
        await ctx.env.reset()
        t = walked = 0
        record = None
        while walked < self.cfg.steps:
            _, record = await _send(ctx, [Action.FORWARD], t)
            t += 1
            walked += 1
            if record.terminated:
                return _end(record, t)
            if record.collisions and self.cfg.stop_on_collision:
                break
        _, record = await _send(ctx, [Action.STOP], t)
        return _end(record, t + 1)
