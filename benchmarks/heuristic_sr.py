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

from common import HEURISTIC_CPU, compose_config

from navharness.runner import run_job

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
    cfg.backbone = {"name": "timed_heuristic"}
    started = time.perf_counter()
    asyncio.run(run_job(cfg, out))
    wall = time.perf_counter() - started
    summary = json.load(open(f"{out}/summary.json"))
    nav = summary.get("navigation", summary)
    print(f"{args.episodes} episodes in {wall:.1f} s ({' '.join(args.overrides) or 'defaults'}); run dir {out}")
    print("  ".join(f"{k.upper()} {nav[k]:.3f}" for k in ("sr", "osr", "spl", "ndtw") if k in nav))
    print(f"{'role':12s} {'calls':>6s} {'mean ms':>8s} {'p50':>6s} {'p95':>6s} {'max':>6s}")
    for role, values in sorted(HEURISTIC_CPU.items()):
        ms = [v * 1000 for v in values]
        print(f"{role:12s} {len(ms):6d} {sum(ms) / len(ms):8.2f} {percentile(ms, 0.5):6.2f} "
              f"{percentile(ms, 0.95):6.2f} {max(ms):6.2f}")


if __name__ == "__main__":
    main()
