"""The compression seam (`memory=`): what history the next call sees, and when it is replaced.

`view` chooses the memory and recent records that the agents' prompts show; `update` runs
after each verification (Algorithm 1, line "memory update") and may replace m and clear r.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

from navharness.types import Feedback, HistoryEntry, Memory

if TYPE_CHECKING:
    from navharness.agents import Agents
    from navharness.recorder import EpisodeRecorder
    from navharness.state import NavState


class Compression(Protocol):
    def view(self, state: "NavState") -> tuple[Memory, list[HistoryEntry]]: ...

    async def update(self, state: "NavState", feedback: Feedback, agents: "Agents", recorder: "EpisodeRecorder") -> None: ...
