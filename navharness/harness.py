"""The harness seam: a harness runs one episode.

A harness gets an `EpisodeContext` (the episode, an async view of its environment, the
backbone, and the recorder that every model call and pose goes through) and returns how
many external decisions it made. It never reads the evaluator's metrics: the runner does,
after the episode.
"""

from __future__ import annotations

import asyncio
import contextlib
from concurrent.futures import Executor
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol, Sequence

from navharness.env import EpisodeEnv
from navharness.images import encode_jpeg
from navharness.types import Action, Episode, ExecutionRecord, Observation, Pose

if TYPE_CHECKING:
    from navharness.backbone import Backbone
    from navharness.recorder import EpisodeRecorder


class AsyncEpisodeEnv:
    """Runs a synchronous EpisodeEnv on the environment's own executor thread.

    A harness that sends frames to a model sets `jpeg_quality`: each observation is then
    JPEG-encoded right there, on the env thread, off the event loop that serves model calls.
    """

    def __init__(self, env: EpisodeEnv, executor: Executor | None):
        self._env = env
        self._executor = executor
        self.jpeg_quality: int | None = None
        self.episode = env.episode
        self.turn_degrees = env.turn_degrees
        self.forward_meters = env.forward_meters
        self.move_budget = env.move_budget

    async def _call(self, fn, *args):
        if self._executor is None:
            return fn(*args)
        return await asyncio.get_running_loop().run_in_executor(self._executor, fn, *args)

    def _encoded(self, obs: Observation) -> Observation:
        if self.jpeg_quality is not None and obs.jpeg is None:
            obs.jpeg = encode_jpeg(obs.rgb, self.jpeg_quality)
        return obs

    def _reset(self) -> Observation:
        return self._encoded(self._env.reset())

    def _step(self, actions: list[Action]) -> tuple[Observation, ExecutionRecord]:
        obs, record = self._env.step(actions)
        return self._encoded(obs), record

    async def reset(self) -> Observation:
        return await self._call(self._reset)

    async def step(self, actions: Sequence[Action]) -> tuple[Observation, ExecutionRecord]:
        return await self._call(self._step, list(actions))

    async def pose(self) -> Pose:
        return await self._call(self._env.pose)

    async def poses(self) -> list[Pose]:
        return await self._call(self._env.poses)

    async def oracle_action(self) -> Action:
        """Next primitive on the geodesic shortest path (only for model-free baselines)."""
        return await self._call(self._env.oracle_action)

    async def finish(self) -> tuple[dict[str, float], list[Pose]]:
        """The evaluator's metrics and the path, then close: one trip to the env thread, whose
        queue every running episode's renders wait in."""
        def measure_and_close():
            try:
                return self._env.evaluate(), self._env.poses()
            finally:
                with contextlib.suppress(Exception):  # nothing is left to lose once measured
                    self._env.close()

        return await self._call(measure_and_close)


@dataclass
class EpisodeContext:
    episode: Episode
    env: AsyncEpisodeEnv
    backbone: "Backbone | None"
    recorder: "EpisodeRecorder"
    max_interactions: int  # T: bound on external decisions (the env enforces the movement budget)
    seed: int
    memory: Any = None  # the run's compression strategy (navharness.compression.Compression)
    verifier: Any = None  # the run's verifier (navharness.verification.Verifier)
    frames: Any = None  # the harness's FrameArchive, if it keeps one (saved with the trace)


@dataclass
class HarnessResult:
    decisions: int  # external decisions (Visuomotor calls, or one per batch for baselines)
    stopped: bool
    end_reason: str  # "stop", "budget", "max_interactions", "error: ..."


class Harness(Protocol):
    async def run(self, ctx: EpisodeContext) -> HarnessResult: ...
