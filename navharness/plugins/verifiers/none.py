"""verifier=none: no verification; the goal advances when the Visuomotor Agent claims it.

There is no stopping verification either: the episode ends only when the agent sends STOP
(or the budget runs out).
"""

from dataclasses import dataclass

from navharness.registry import register
from navharness.types import Feedback


@dataclass
class NoVerifierConfig:
    name: str = "none"


@register("verifier", "none", config=NoVerifierConfig)
class NoVerifier:
    self_report = "claim"

    def __init__(self, cfg: NoVerifierConfig):
        self.cfg = cfg

    async def verify(self, state, agents, act):
        claimed = bool(act.goal_reached)
        return Feedback(completed=claimed, text="executor claims the goal is reached" if claimed else "",
                        source="none")
