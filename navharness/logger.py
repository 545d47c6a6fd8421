"""The logger seam (`logger=`): receives each episode record and the run summary.

A logger is built per Hydra job with the job's output dir and resolved config (secrets
already removed) and closed at job end, so multirun in one process starts clean each job.
"""

from __future__ import annotations

from typing import Protocol


class Logger(Protocol):
    def log_episode(self, record: dict) -> None: ...

    def log_summary(self, summary: dict) -> None: ...

    def close(self) -> None: ...
