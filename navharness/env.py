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

from dataclasses import dataclass
from typing import Callable, Protocol, Sequence

from navharness.types import Action, Episode, ExecutionRecord, Observation, Pose


@dataclass
class MoveCounter:
    """N_move against the movement budget, and whether the episode has ended."""

    move_budget: int
    moves: int = 0
    stopped: bool = False
    terminated: bool = False

    def __post_init__(self) -> None:
        self.terminated = self.terminated or self.move_budget <= 0


def execute_batch(actions: Sequence[Action | str], counter: MoveCounter, move: Callable[[Action], bool]) -> ExecutionRecord:
    """The batch semantics every environment shares (the paper's realized prefix a^exec).

    Primitives run in order through `move` (which returns True when a FORWARD was blocked).
    STOP ends the episode and costs no budget; nothing runs after it. The move that uses up
    the budget ends the episode at once, so a STOP after it, in this batch or a later one,
    never runs.
    """
    requested = [Action(a) for a in actions]
    executed: list[Action] = []
    collisions: list[int] = []
    reason = "the episode is over" if counter.terminated else ""
    for action in requested:
        if counter.terminated:
            break
        executed.append(action)
        if action is Action.STOP:
            counter.stopped = counter.terminated = True
            reason = "stopped" if len(executed) == len(requested) else "stopped (primitives after STOP are not executed)"
            break
        if move(action) and action is Action.FORWARD:
            collisions.append(len(executed) - 1)
        counter.moves += 1
        if counter.moves >= counter.move_budget:
            counter.terminated = True
            reason = "movement budget exhausted"
    return ExecutionRecord(requested, executed, collisions, counter.moves, counter.move_budget - counter.moves,
                           stopped=counter.stopped, terminated=counter.terminated, reason=reason)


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
    """Optionally also `warm_up(episodes)`: one-time set-up (a renderer, a simulator, scenes) that
    the runner calls on the env thread before the first episode, so no episode's time includes it."""

    def episodes(self) -> list[Episode]: ...

    def open(self, episode: Episode) -> EpisodeEnv: ...

    def close(self) -> None: ...
