"""Shared by the benchmark scripts: compose the app's config exactly as the CLI would."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from collections import defaultdict
from contextlib import contextmanager
from dataclasses import dataclass

from hydra import compose, initialize_config_module
from omegaconf import DictConfig

from navharness import registry
from navharness.plugins.backbones.scripted import role_of


def compose_config(overrides: list[str]) -> DictConfig:
    with initialize_config_module(config_module="navharness.conf", version_base="1.3"):
        return compose(config_name="config", overrides=overrides)


@contextmanager
def serve_subprocess(*flags: str):
    """navharness-serve in its own process (as a real provider would be); yields the process, with `.url`."""
    proc = subprocess.Popen([sys.executable, "-m", "navharness.serve", "--port", "0", *flags],
                            stdout=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()
        if "listening on" not in line:
            raise RuntimeError(f"navharness-serve did not start: {line!r}")
        proc.url = line.rsplit(" ", 1)[-1].strip()
        yield proc
    finally:
        proc.terminate()
        proc.wait(timeout=10)


def process_cpu_s(pid: int | None = None) -> float:
    """User + system CPU seconds of a process so far (this one by default), from /proc."""
    fields = open(f"/proc/{pid or 'self'}/stat").read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


# The heuristic backbone behind a stopwatch: CPU seconds of each `complete` call, by role.
HEURISTIC_CPU: dict[str, list[float]] = defaultdict(list)


@dataclass
class TimedHeuristicConfig:
    name: str = "timed_heuristic"


@registry.register("backbone", "timed_heuristic", config=TimedHeuristicConfig)
class TimedHeuristic:
    """The heuristic backbone; the event-loop thread's CPU inside each call goes to HEURISTIC_CPU."""

    supports_tools = False

    def __init__(self, cfg):
        self.inner = registry.build("backbone", {"name": "heuristic"})
        self.model = self.inner.model

    async def complete(self, messages, **kwargs):
        started = time.thread_time()
        completion = await self.inner.complete(messages, **kwargs)  # no awaits inside: all of it is CPU
        HEURISTIC_CPU[role_of(messages)].append(time.thread_time() - started)
        return completion

    async def aclose(self):
        await self.inner.aclose()
