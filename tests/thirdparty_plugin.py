"""A stand-in for a third-party package's plugin module (loaded through an entry point)."""

from dataclasses import dataclass

from navharness.registry import register

LOADED = []


@dataclass
class KeepNothingConfig:
    name: str = "keep_nothing"
    factor: int = 1


@register("memory", "keep_nothing", config=KeepNothingConfig)
class KeepNothing:
    def __init__(self, cfg):
        self.cfg = cfg
        LOADED.append(cfg)

    def view(self, state):
        return state.memory, []

    async def update(self, state, feedback, agents, recorder):
        return None
