"""The environment seam: what a navigation environment plugin must provide.

An environment is built once per run from its config node. It lists its episodes and opens
one `EpisodeEnv` per episode. The agent side only ever sees observations and execution
records; `evaluate()` is the evaluator's view (habitat's measure/sensor split) and is read
by the runner after the episode, never by a harness.

Environment calls are synchronous. The runner serialises them on one thread per
environment (MiniWorld's GL context is not thread-safe) so model calls of other episodes
keep running meanwhile.
"""

from __future__ import annotations

from typing import Protocol, Sequence

from navharness.types import Action, Episode, ExecutionRecord, Observation, Pose


class EpisodeEnv(Protocol):
    episode: Episode
    turn_degrees: float  # size of one LEFT/RIGHT primitive
    forward_meters: float
    move_budget: int

    def reset(self) -> Observation: ...

    def step(self, actions: Sequence[Action]) -> tuple[Observation, ExecutionRecord]:
        """Execute the batch in order; nothing runs after STOP; the move that exhausts the budget ends the episode."""
        ...

    def pose(self) -> Pose:
        """The agent's pose, for traces and oracle baselines (not shown to model agents)."""
        ...

    def poses(self) -> list[Pose]:
        """Pose after reset and after every executed movement primitive (STOP adds none)."""
        ...

    def oracle_action(self) -> Action:
        """Next primitive on the geodesic shortest path, STOP at the goal (model-free baselines only)."""
        ...

    def evaluate(self) -> dict[str, float]:
        """VLN-CE metrics of the episode so far: ne, osr, sr, spl, ndtw, sdtw, pl, steps."""
        ...

    def close(self) -> None: ...


class Environment(Protocol):
    def episodes(self) -> list[Episode]: ...

    def open(self, episode: Episode) -> EpisodeEnv: ...

    def close(self) -> None: ...
