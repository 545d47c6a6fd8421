"""Harness overhead per external decision: CPU time outside the backbone and the environment.

    python benchmarks/overhead.py --episodes 4 --interactions 20

Runs NavHarness (memory=goal, verifier=llm) on the embedded benchmark with the heuristic
backbone in-process, at concurrency 1. The environment runs on its own thread, so the event
loop thread's CPU time (time.thread_time) minus the CPU time spent inside the backbone's
`complete` is the harness: prompt building, context rendering, JPEG/base64 encoding,
parsing, accounting and result files. Target: <= 2 ms per decision.
"""

from __future__ import annotations

import argparse
import asyncio
import tempfile
import time

from common import HEURISTIC_CPU, compose_config

from navharness.runner import run_job

def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=4)
    parser.add_argument("--interactions", type=int, default=20)
    parser.add_argument("--env", default="embedded_r2r")
    parser.add_argument("--save-frames", default="true")
    args = parser.parse_args()
    out = tempfile.mkdtemp(prefix="nh-overhead-")
    cfg = compose_config([f"env={args.env}", "backbone=heuristic", f"run.episodes={args.episodes}", "run.concurrency=1",
                          f"run.max_interactions={args.interactions}", "run.progress=false", f"run.save_frames={args.save_frames}"])
    cfg.backbone = {"name": "timed_heuristic"}
    started_cpu, started_wall = time.thread_time(), time.perf_counter()
    asyncio.run(run_job(cfg, out))
    loop_cpu, wall = time.thread_time() - started_cpu, time.perf_counter() - started_wall
    from navharness.results import read_jsonl

    episodes = read_jsonl(f"{out}/episodes.jsonl")
    decisions = sum(e["decisions"] for e in episodes)
    calls = sum(e["tokens"]["calls"] for e in episodes)
    backbone_cpu = sum(sum(v) for v in HEURISTIC_CPU.values())
    harness = loop_cpu - backbone_cpu
    print(f"episodes {len(episodes)}, decisions {decisions}, model calls {calls}, wall {wall:.2f} s")
    print(f"event-loop thread CPU {loop_cpu * 1000:.1f} ms, of which backbone {backbone_cpu * 1000:.1f} ms")
    print(f"harness overhead: {harness / decisions * 1000:.2f} ms per decision ({harness / calls * 1000:.2f} ms per call)")


if __name__ == "__main__":
    main()
