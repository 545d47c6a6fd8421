"""verifier=self: no separate call; the Visuomotor Agent judges its own progress in its reply.

The judgment is made before the movements run, from the current view and the planned
batch: exactly the "intended actions as evidence" that the paper's Verify Agent avoids.
"""

from dataclasses import dataclass

from navharness.registry import register
from navharness.types import Feedback


@dataclass
class SelfVerifierConfig:
    name: str = "self"


@register("verifier", "self", config=SelfVerifierConfig)
class SelfVerifier:
    self_report = "self_check"

    def __init__(self, cfg: SelfVerifierConfig):
        self.cfg = cfg

    async def verify(self, state, agents, act):
        a = act.assessment or {}
        return Feedback(
            completed=bool(a.get("completed")),
            needs_revision=bool(a.get("needs_revision")) and not a.get("completed"),
            stop=bool(a.get("stop")),
            text=a.get("answer") or "(no self-assessment)",
            source="self",
        )
