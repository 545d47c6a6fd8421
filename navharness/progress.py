"""A progress bar with live SR, tokens and cost, and the end-of-run table."""

from __future__ import annotations

import sys
from typing import Any

from tqdm import tqdm


class Progress:
    def __init__(self, total: int, done: list[dict[str, Any]], enabled: bool = True):
        self.records = list(done)
        self.bar = tqdm(total=total, initial=len(done), desc="episodes", unit="ep", disable=not enabled,
                        dynamic_ncols=True, file=sys.stderr)
        self._postfix()

    def update(self, record: dict[str, Any]) -> None:
        self.records.append(record)
        self.bar.update(1)
        self._postfix()

    def _postfix(self) -> None:
        if not self.records:
            return
        n = len(self.records)
        sr = sum(bool(r.get("sr")) for r in self.records) / n
        tokens = sum(r["tokens"]["total_tokens"] for r in self.records)
        cost = sum(r["tokens"]["cost"] for r in self.records)
        errors = sum(r.get("status") != "ok" for r in self.records)
        self.bar.set_postfix_str(f"SR {100 * sr:.0f}% | {tokens / 1000:.1f}k tok | ${cost:.3f}" + (f" | {errors} err" if errors else ""))

    def close(self) -> None:
        self.bar.close()


def format_summary(summary: dict[str, Any]) -> str:
    """The table printed at the end of a run (rates as percentages)."""
    eff = summary.get("efficiency", {})
    rows = [
        ("episodes", f"{summary['episodes']} ({summary['ok']} ok, {summary['errors']} errors)"),
        ("SR / OSR", f"{_pct(summary.get('sr'))} / {_pct(summary.get('osr'))}"),
        ("SPL / nDTW / SDTW", f"{_pct(summary.get('spl'))} / {_pct(summary.get('ndtw'))} / {_pct(summary.get('sdtw'))}"),
        ("NE / PL (m)", f"{_num(summary.get('ne'))} / {_num(summary.get('pl'))}"),
        ("steps", _num(summary.get("steps"), 1)),
        ("tokens / episode", f"input {_k(eff.get('input_tokens'))}, cached {_k(eff.get('cached_tokens'))}, "
                             f"total {_k(eff.get('total_tokens'))}"),
        ("per decision", f"{_num(eff.get('images_per_decision'), 2)} images, {_k(eff.get('text_chars_per_decision'))} chars"),
        ("cost / episode", f"${_num(eff.get('cost'), 4)}"),
    ]
    if eff.get("excluded_incomplete_usage"):
        rows.append(("excluded (usage)", str(eff["excluded_incomplete_usage"])))
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"{k.ljust(width)}  {v}" for k, v in rows)


def _pct(x) -> str:
    return "-" if x is None else f"{100 * x:.1f}%"


def _num(x, digits: int = 2) -> str:
    return "-" if x is None else f"{x:.{digits}f}"


def _k(x) -> str:
    return "-" if x is None else f"{x / 1000:.1f}k"
