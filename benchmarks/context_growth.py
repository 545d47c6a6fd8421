"""Context growth: input tokens per external decision, memory=none vs memory=goal, on embedded_rxr.

    python benchmarks/context_growth.py --episodes 3 --interactions 40

Tokens are counted by navharness-serve (a real tokenizer and a per-image formula), serving the
heuristic backbone in its own process. Prints, per decision index, the mean input tokens of
the Visuomotor call over the episodes that reached it, with how many of those episodes had a
compression just before it.
"""

from __future__ import annotations

import argparse
import asyncio
import tempfile
from collections import defaultdict

from common import compose_config, serve_subprocess

from navharness.results import read_jsonl
from navharness.runner import run_job


def series(out: str) -> dict[int, tuple[float, int, int]]:
    by_decision = defaultdict(list)
    for episode in read_jsonl(f"{out}/episodes.jsonl"):
        for d in episode["input_per_decision"]:
            by_decision[d["decision"]].append(d)
    return {k: (sum(d["input_tokens"] for d in v) / len(v), sum(d["after_compression"] for d in v), len(v))
            for k, v in sorted(by_decision.items())}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=3)
    parser.add_argument("--interactions", type=int, default=40)
    parser.add_argument("--env", default="embedded_rxr")
    args = parser.parse_args()
    results = {}
    with serve_subprocess() as server:
        for memory in ("none", "goal"):
            out = tempfile.mkdtemp(prefix=f"nh-context-{memory}-")
            cfg = compose_config([f"env={args.env}", f"memory={memory}", "backbone=vllm", "backbone.model=hosted_vllm/heuristic",
                                  f"backbone.api_base={server.url}", f"run.episodes={args.episodes}", "run.progress=false",
                                  f"run.max_interactions={args.interactions}", "run.save_frames=false"])
            asyncio.run(run_job(cfg, out))
            results[memory] = series(out)
            totals = [e["tokens"]["total_tokens"] for e in read_jsonl(f"{out}/episodes.jsonl")]
            print(f"memory={memory}: mean total tokens per episode {sum(totals) / len(totals):,.0f}  ({out})")
    print(f"{'decision':>8} {'none: input':>12} {'goal: input':>12} {'goal: compressed before':>24}")
    for k in sorted(set(results["none"]) | set(results["goal"])):
        none = results["none"].get(k)
        goal = results["goal"].get(k)
        print(f"{k:>8} {none[0] if none else float('nan'):>12.0f} {goal[0] if goal else float('nan'):>12.0f} "
              f"{(f'{goal[1]}/{goal[2]}' if goal else '-'):>24}")


if __name__ == "__main__":
    main()
