"""The shared navigation state of the paper's appendix, as plain dataclasses.

Names follow the paper: an observation o_t, an action batch a_t and its realized prefix
a_t^exec, an execution record e_{t+1}, a goal (g_k, q_k), feedback p, memory m, recent
history r and the trajectory T. Everything here is data: no agent logic.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import Any

import numpy as np


class Action(str, enum.Enum):
    """The four primitives: FORWARD 0.25 m, LEFT/RIGHT one turn step, STOP."""

    FORWARD = "FORWARD"
    LEFT = "LEFT"
    RIGHT = "RIGHT"
    STOP = "STOP"


@dataclass
class Observation:
    """What the agent sees after a step: first-person RGB (H, W, 3 uint8), optional depth."""

    rgb: np.ndarray
    depth: np.ndarray | None = None
    jpeg: bytes | None = None  # the RGB as JPEG, when encoded on the env thread (AsyncEpisodeEnv.jpeg_quality)


@dataclass
class Pose:
    """Agent pose in world coordinates (x, y, z with y up; heading in radians)."""

    position: tuple[float, float, float]
    heading: float


@dataclass
class ExecutionRecord:
    """e_{t+1}: what the environment actually did with a requested batch.

    `executed` is the realized prefix: the environment may stop early (STOP, budget,
    termination). No primitive after STOP is ever executed.
    """

    requested: list[Action]
    executed: list[Action]
    collisions: list[int] = field(default_factory=list)  # indices into `executed` that hit something
    moves_used: int = 0  # N_move after this batch (STOP costs nothing)
    moves_left: int = 0
    stopped: bool = False  # STOP was executed
    terminated: bool = False  # the episode is over (STOP or budget)
    reason: str = ""  # why the batch ended early, if it did

    def describe(self) -> str:
        """A plain-language account for the agents (no evaluator state)."""
        counts: list[str] = []
        for a in self.executed:
            if counts and counts[-1].split(" x")[0] == a.value:
                name, n = counts[-1].split(" x")
                counts[-1] = f"{name} x{int(n) + 1}"
            else:
                counts.append(f"{a.value} x1")
        text = "executed " + (", ".join(counts) if counts else "nothing")
        if len(self.executed) < len(self.requested):
            text += f" ({len(self.executed)} of {len(self.requested)} requested)"
        if self.collisions:
            text += f"; blocked by an obstacle on {len(self.collisions)} forward step(s)"
        if self.reason:
            text += f"; {self.reason}"
        text += f"; movement budget left: {self.moves_left}"
        return text


@dataclass
class Goal:
    """(g_k, q_k): a local goal and the question that verifies it."""

    index: int
    text: str
    question: str
    is_final: bool = False  # the goal whose completion is the instructed stopping condition


@dataclass
class Feedback:
    """p: the Verify Agent's judgment of the active goal from the observed outcome."""

    completed: bool = False  # d: the active goal is verified complete
    needs_revision: bool = False  # rho: the goal no longer fits the scene
    stop: bool = False  # sigma: the instructed stopping condition is verified
    text: str = ""  # answer to q, evidence, what remains, next step
    source: str = "llm"  # which verifier produced it

    def describe(self) -> str:
        status = "complete" if self.completed else "needs revision" if self.needs_revision else "not yet complete"
        if self.stop:
            status += "; stopping condition verified"
        return f"[{status}] {self.text}".strip()


@dataclass
class ExecutionEvent:
    """v_t = (g, q, o_t, a_t, e_{t+1}, o_{t+1}); frames are indices into the episode's frame archive."""

    t: int
    goal: Goal
    frame_before: int
    batch: list[Action]
    record: ExecutionRecord
    frame_after: int
    reasoning: str = ""  # the Visuomotor Agent's stated interpretation (not an observation)


@dataclass
class FeedbackEvent:
    """p_{t+1} appended to r after verification."""

    t: int
    goal: Goal
    feedback: Feedback
    frame: int  # the observation that was judged


HistoryEntry = ExecutionEvent | FeedbackEvent


@dataclass
class Memory:
    """m: route summary, verification outcomes, one keyframe per verification point."""

    route_summary: str = ""
    verifications: list[str] = field(default_factory=list)
    keyframes: list[int] = field(default_factory=list)  # frame indices

    def is_empty(self) -> bool:
        return not (self.route_summary or self.verifications or self.keyframes)

    def snapshot(self) -> dict[str, Any]:
        return {
            "route_summary": self.route_summary,
            "verifications": list(self.verifications),
            "keyframes": list(self.keyframes),
        }


@dataclass
class Episode:
    """One VLN episode in the VLN-CE schema (fields a loader fills; `info` keeps the rest)."""

    episode_id: str
    scene_id: str
    instruction: str
    start_position: list[float]
    start_rotation: list[float]  # quaternion x, y, z, w
    reference_path: list[list[float]]
    goals: list[dict[str, Any]]  # [{"position": [x, y, z], "radius": r}]
    trajectory_id: int | str | None = None
    geodesic_distance: float | None = None
    info: dict[str, Any] = field(default_factory=dict)
