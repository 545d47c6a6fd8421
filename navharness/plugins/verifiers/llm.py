"""verifier=llm (the paper): a separate Verify Agent call after every interaction."""

from dataclasses import dataclass

from navharness.registry import register


@dataclass
class LLMVerifierConfig:
    name: str = "llm"


@register("verifier", "llm", config=LLMVerifierConfig)
class LLMVerifier:
    self_report = ""

    def __init__(self, cfg: LLMVerifierConfig):
        self.cfg = cfg

    async def verify(self, state, agents, act):
        return await agents.verify(state)
