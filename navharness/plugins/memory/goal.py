"""memory=goal (the paper): compress only at verified goal completion.

On completion, m+ = M(x, m-, r, g, q, p) and r is cleared. A revision, or no verdict,
leaves m unchanged and r growing, so unresolved evidence is never summarised away.
"""

from dataclasses import dataclass

from navharness.registry import register


@dataclass
class GoalCompressionConfig:
    name: str = "goal"


@register("memory", "goal", config=GoalCompressionConfig)
class GoalCompression:
    def __init__(self, cfg: GoalCompressionConfig):
        self.cfg = cfg

    def view(self, state):
        return state.memory, state.recent

    async def update(self, state, feedback, agents, recorder) -> None:
        if not feedback.completed:
            return
        dropped = len(state.recent)
        state.memory = await agents.summarize(state, feedback)
        state.recent = []
        recorder.event("compression", t=state.t, goal=state.goal.index, entries_replaced=dropped,
                       memory=state.memory.snapshot())
