"""The verifier seam (`verifier=`): feedback p_{t+1} on the active goal after an interaction.

`self_report` names the prompt addition the Visuomotor Agent needs for this verifier
("" for none, "self_check" when it judges its own progress, "claim" when it only claims
completion).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

from navharness.types import Feedback

if TYPE_CHECKING:
    from navharness.agents import ActReply, Agents
    from navharness.state import NavState


class Verifier(Protocol):
    self_report: str

    async def verify(self, state: "NavState", agents: "Agents", act: "ActReply") -> Feedback: ...
