"""Success rate of the offline heuristic backbone, and its CPU time per call by role.

    python benchmarks/heuristic_sr.py --episodes 30                       # the default job
    python benchmarks/heuristic_sr.py --episodes 10 env=embedded_rxr verifier=self

Extra arguments are Hydra overrides of the app's config. The job runs in-process at
concurrency 1 with the heuristic behind a wrapper that times each `complete` call on the
event-loop thread (time.thread_time: its own CPU, not the environment's). Target: well under
20 ms per call at 640x480.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import tempfile
import time
from collections import defaultdict
from dataclasses import dataclass

from common import compose_config

from navharness import registry
from navharness.plugins.backbones.heuristic.requests import read_request
from navharness.runner import run_job

CPU: dict[str, list[float]] = defaultdict(list)  # role -> seconds per call


@dataclass
class TimedConfig:
    name: str = "timed_heuristic_sr"


@registry.register("backbone", "timed_heuristic_sr", config=TimedConfig)
class TimedHeuristic:
    """The heuristic backbone, with the CPU time of each call recorded by role."""

    def __init__(self, cfg):
        self.inner = registry.build("backbone", {"name": "heuristic"})
        self.model = self.inner.model
        self.supports_tools = False

    async def complete(self, messages, **kwargs):
        started = time.thread_time()
        completion = await self.inner.complete(messages, **kwargs)  # no awaits inside: all of it is CPU
        CPU[read_request(messages).role].append(time.thread_time() - started)
        return completion

    async def aclose(self):
        await self.inner.aclose()


def percentile(values: list[float], q: float) -> float:
    values = sorted(values)
    return values[min(len(values) - 1, int(q * len(values)))] if values else 0.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=30)
    parser.add_argument("overrides", nargs="*", help="Hydra overrides, e.g. env=embedded_rxr memory=none")
    args = parser.parse_args()
    out = tempfile.mkdtemp(prefix="nh-heuristic-")
    cfg = compose_config([f"run.episodes={args.episodes}", "run.concurrency=1", "run.progress=false",
                          "run.save_frames=false", *args.overrides])
    cfg.backbone = {"name": "timed_heuristic_sr"}
    started = time.perf_counter()
    asyncio.run(run_job(cfg, out))
    wall = time.perf_counter() - started
    summary = json.load(open(f"{out}/summary.json"))
    nav = summary.get("navigation", summary)
    print(f"{args.episodes} episodes in {wall:.1f} s ({' '.join(args.overrides) or 'defaults'}); run dir {out}")
    print("  ".join(f"{k.upper()} {nav[k]:.3f}" for k in ("sr", "osr", "spl", "ndtw") if k in nav))
    print(f"{'role':12s} {'calls':>6s} {'mean ms':>8s} {'p50':>6s} {'p95':>6s} {'max':>6s}")
    for role, values in sorted(CPU.items()):
        ms = [v * 1000 for v in values]
        print(f"{role:12s} {len(ms):6d} {sum(ms) / len(ms):8.2f} {percentile(ms, 0.5):6.2f} "
              f"{percentile(ms, 0.95):6.2f} {max(ms):6.2f}")


if __name__ == "__main__":
    main()
