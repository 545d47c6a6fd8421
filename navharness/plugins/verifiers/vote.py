"""verifier=vote: k Verify Agent samples; each flag is decided by strict majority.

The feedback text is that of the first sample whose completion verdict agrees with the
majority, prefixed with the tally, so the history shows how split the votes were.
"""

from dataclasses import dataclass
from typing import Optional

from navharness.registry import ConfigError, register
from navharness.types import Feedback


@dataclass
class VoteVerifierConfig:
    name: str = "vote"
    samples: int = 3
    temperature: Optional[float] = 0.7  # sampling temperature of the votes (null: backbone default)


@register("verifier", "vote", config=VoteVerifierConfig)
class VoteVerifier:
    self_report = ""

    def __init__(self, cfg: VoteVerifierConfig):
        if cfg.samples < 1:
            raise ConfigError("verifier=vote: samples must be at least 1")
        self.cfg = cfg

    async def verify(self, state, agents, act):
        votes = []
        for i in range(self.cfg.samples):  # sequential: later samples reuse the cached prompt prefix
            votes.append(await agents.verify(state, sample=i, temperature=self.cfg.temperature))
        majority = lambda flag: sum(getattr(v, flag) for v in votes) * 2 > len(votes)  # noqa: E731
        completed, revision, stop = majority("completed"), majority("needs_revision"), majority("stop")
        chosen = next((v for v in votes if v.completed == completed), votes[0])
        tally = f"{sum(v.completed for v in votes)}/{len(votes)} votes for completion"
        return Feedback(completed=completed, needs_revision=revision and not completed, stop=stop,
                        text=f"({tally}) {chosen.text}", source="vote")
