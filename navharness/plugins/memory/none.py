"""memory=none ("Off"): every call sees the whole history; nothing is ever compressed."""

from dataclasses import dataclass

from navharness.registry import register


@dataclass
class NoCompressionConfig:
    name: str = "none"


@register("memory", "none", config=NoCompressionConfig)
class NoCompression:
    def __init__(self, cfg: NoCompressionConfig):
        self.cfg = cfg

    def view(self, state):
        return state.memory, state.recent

    async def update(self, state, feedback, agents, recorder) -> None:
        return None
