"""Token usage of one model call, normalised as the paper's appendix counts it.

input_tokens includes cached tokens; output_tokens includes reasoning tokens. Nothing is
counted twice: total = input + output.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any


@dataclass
class Usage:
    input_tokens: int = 0  # I_j, cached included
    cached_tokens: int = 0  # C_j (cache reads)
    cache_write_tokens: int = 0
    output_tokens: int = 0  # O_j, reasoning included
    reasoning_tokens: int = 0
    cost: float = 0.0  # USD, 0 where unknown
    complete: bool = True  # False when the provider returned no usage
    raw: dict[str, Any] | None = field(default=None, repr=False)  # the provider's usage, unmodified

    @property
    def total_tokens(self) -> int:
        return self.input_tokens + self.output_tokens

    def __add__(self, other: "Usage") -> "Usage":
        return Usage(
            input_tokens=self.input_tokens + other.input_tokens,
            cached_tokens=self.cached_tokens + other.cached_tokens,
            cache_write_tokens=self.cache_write_tokens + other.cache_write_tokens,
            output_tokens=self.output_tokens + other.output_tokens,
            reasoning_tokens=self.reasoning_tokens + other.reasoning_tokens,
            cost=self.cost + other.cost,
            complete=self.complete and other.complete,
            raw=None,
        )

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["total_tokens"] = self.total_tokens
        return d
