"""logger=none: results go to the run dir only."""

from dataclasses import dataclass

from navharness.registry import register


@dataclass
class NoLoggerConfig:
    name: str = "none"


@register("logger", "none", config=NoLoggerConfig)
class NoLogger:
    def __init__(self, cfg: NoLoggerConfig, **_):
        self.cfg = cfg

    def log_episode(self, record: dict) -> None:
        pass

    def log_summary(self, summary: dict) -> None:
        pass

    def close(self) -> None:
        pass
