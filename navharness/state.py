"""z_t = (o_t, m_t, r_t, g_k, q_k, p_t) and the trajectory T: the navigation state of one episode."""

from __future__ import annotations

from dataclasses import dataclass, field

from navharness.images import FrameArchive
from navharness.types import Action, ExecutionEvent, Goal, HistoryEntry, Memory, Feedback


@dataclass
class TrajectoryStep:
    executed: list[Action]  # a_t^exec, the realized prefix
    frame: int  # o_{t+1}


@dataclass
class NavState:
    instruction: str
    frames: FrameArchive
    current_frame: int  # o_t
    memory: Memory = field(default_factory=Memory)  # m
    recent: list[HistoryEntry] = field(default_factory=list)  # r
    goal: Goal | None = None  # (g_k, q_k)
    feedback: Feedback | None = None  # p_t, None when empty
    trajectory: list[TrajectoryStep] = field(default_factory=list)  # T after o_0
    t: int = 0  # interactions so far
    k: int = 0  # goal updates so far
    moves_left: int = 0
    terminated: bool = False

    def interactions(self) -> list[list[HistoryEntry]]:
        """r grouped per interaction: an execution event and the feedback that followed it."""
        groups: list[list[HistoryEntry]] = []
        for entry in self.recent:
            if isinstance(entry, ExecutionEvent) or not groups:
                groups.append([entry])
            else:
                groups[-1].append(entry)
        return groups


def frames_of(entries: list[HistoryEntry]) -> list[int]:
    """Frames referenced by history entries, oldest first, without repeats."""
    seen: dict[int, None] = {}
    for entry in entries:
        if isinstance(entry, ExecutionEvent):
            seen[entry.frame_before] = None
            seen[entry.frame_after] = None
        else:
            seen[entry.frame] = None
    return list(seen)
