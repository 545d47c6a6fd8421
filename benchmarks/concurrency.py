"""Concurrency efficiency: N episodes against navharness-serve with 200 ms latency, at concurrency 1 and 16.

    python benchmarks/concurrency.py --episodes 100 --latency-ms 200 --interactions 4   # about 5 minutes

Both runs happen in this process, one after the other, on the same episodes. An episode's
critical path is its wall time when it runs alone (concurrency 1); the ideal wall time at
concurrency c is the sum of critical paths / c (with N >= c), and
efficiency = ideal wall / measured wall, the measured wall running from the first episode's
start to the last one's end (set-up of the environment and backbone excluded). The server
runs in its own process, as a provider would. Target: >= 0.85 at 16.
"""

from __future__ import annotations

import argparse
import asyncio
import heapq
import os
import tempfile

from common import compose_config, process_cpu_s, serve_subprocess

from navharness.results import read_jsonl
from navharness.runner import run_job


def packed_wall(paths: list[float], slots: int) -> float:
    """The wall of a runner without overhead that starts each episode, in order, in the first free slot."""
    free = [0.0] * slots
    for path in paths:
        heapq.heappush(free, heapq.heappop(free) + path)
    return max(free)


async def measure(args) -> None:
    with serve_subprocess("--latency-ms", str(args.latency_ms)) as server:
        base = [f"env={args.env}", "backbone=vllm", "backbone.model=hosted_vllm/heuristic", f"backbone.api_base={server.url}",
                f"backbone.concurrency={args.concurrency}", f"run.episodes={args.episodes}",
                f"run.max_interactions={args.interactions}", "run.progress=false", "run.save_frames=false",
                f"env.width={args.width}", f"env.height={args.height}"]
        results = {}
        for c in (1, args.concurrency):
            out = tempfile.mkdtemp(prefix=f"nh-conc{c}-")
            cfg = compose_config(base + [f"run.concurrency={c}"])
            cpu = process_cpu_s(), process_cpu_s(server.pid)
            await run_job(cfg, out)
            cpu = process_cpu_s() - cpu[0], process_cpu_s(server.pid) - cpu[1]
            episodes = read_jsonl(f"{out}/episodes.jsonl")
            # the episodes' wall: first start to last end (environment and backbone set-up excluded)
            wall = max(e["started_at"] + e["duration_s"] for e in episodes) - min(e["started_at"] for e in episodes)
            results[c] = (wall, {e["episode_id"]: e["duration_s"] for e in episodes}, cpu)
        wall1, paths, _ = results[1]
        wall_c, shared, (client_cpu, server_cpu) = results[args.concurrency]
        slots = min(args.concurrency, len(paths))
        ideal = sum(paths.values()) / slots
        print(f"episodes: {len(paths)}, interactions per episode <= {args.interactions}, latency {args.latency_ms} ms, "
              f"frames {args.width}x{args.height}")
        print(f"concurrency 1:  wall {wall1:7.2f} s  (sum of critical paths {sum(paths.values()):.2f} s, "
              f"longest {max(paths.values()):.2f} s: no wall can be shorter)")
        print(f"concurrency {args.concurrency}: wall {wall_c:7.2f} s  ideal {ideal:.2f} s  efficiency {ideal / wall_c:.3f}")
        # the loss, in two parts: episodes slowed by sharing the machine, and slots idle at the end
        print(f"  episodes took {sum(shared.values()) / sum(paths.values()) - 1:+.1%} longer than alone; "
              f"wall {wall_c / (sum(shared.values()) / slots) - 1:+.1%} over their sum / {slots} (slots idle at the end)")
        packed = packed_wall(list(paths.values()), slots)  # paths are in the order the runner starts them
        print(f"  a runner without overhead, same order: wall {packed:.2f} s, efficiency {ideal / packed:.3f} "
              f"(the best this order of unequal episodes allows)")
        print(f"  CPU during that run: navharness {client_cpu:.2f} s, server {server_cpu:.2f} s, on {os.cpu_count()} cores")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    # the main job's 100: the slots left idle while the last episodes finish weigh less the more episodes there are
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--concurrency", type=int, default=16)
    parser.add_argument("--latency-ms", type=float, default=200)
    parser.add_argument("--interactions", type=int, default=4)
    parser.add_argument("--env", default="embedded_r2r")
    # 640x480 is the paper's camera; on 2 cores its software (llvmpipe) rendering competes for the CPU
    parser.add_argument("--width", type=int, default=640)
    parser.add_argument("--height", type=int, default=480)
    asyncio.run(measure(parser.parse_args()))


if __name__ == "__main__":
    main()
