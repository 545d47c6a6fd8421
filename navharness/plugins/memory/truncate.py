"""memory=truncate ("native"): keep the last K interactions and/or fit a token budget.

The oldest interactions are dropped first, whole (an execution event is never separated
from its feedback). Nothing is summarised; the state keeps the full r, only the view is cut.
The token estimate is chars/4 for text plus a fixed cost per attached image.
"""

from dataclasses import dataclass
from typing import Optional

from navharness.context import describe_entry
from navharness.registry import ConfigError, register


@dataclass
class TruncateConfig:
    name: str = "truncate"
    keep_last: Optional[int] = 8  # interactions; null = no count limit
    token_budget: Optional[int] = None  # estimated history tokens; null = no budget
    chars_per_token: float = 4.0
    tokens_per_image: int = 765
    compact: bool = False  # harness=single_agent: summarise the dropped turns instead (coding-agent compaction)


@register("memory", "truncate", config=TruncateConfig)
class Truncate:
    def __init__(self, cfg: TruncateConfig):
        if cfg.keep_last is not None and cfg.keep_last < 1:
            raise ConfigError("memory=truncate: keep_last must be at least 1 (or null)")
        self.cfg = cfg

    def view(self, state):
        groups = state.interactions()
        if self.cfg.keep_last is not None:
            groups = groups[-self.cfg.keep_last :]
        if self.cfg.token_budget is not None:
            kept, used = [], 0
            for group in reversed(groups):
                cost = sum(self.estimate(e) for e in group)
                if kept and used + cost > self.cfg.token_budget:
                    break
                kept.append(group)
                used += cost
            groups = kept[::-1]
        return state.memory, [e for g in groups for e in g]

    def estimate(self, entry) -> int:
        text = describe_entry(entry)
        return int(len(text) / self.cfg.chars_per_token) + self.cfg.tokens_per_image * text.count("{frame ")

    async def update(self, state, feedback, agents, recorder) -> None:
        return None
