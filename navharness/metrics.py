"""VLN-CE episode metrics, computed the way jacobkrantz/VLN-CE computes them.

Sources read (VLN-CE at 729d141, habitat-lab at 0fb6f43):
- NE: habitat-lab ``DistanceToGoal`` (habitat/tasks/nav/nav.py:939) = geodesic distance from the
  agent to the list of goal positions, i.e. to the nearest goal.
- SR: habitat-lab ``Success`` (nav.py:503): 1 iff STOP was called and NE < success_distance
  (strict ``<``). VLN-CE sets success_distance to 3.0 (habitat-lab's own default is 0.2).
- OSR: VLN-CE ``OracleSuccess`` (habitat_extensions/measures.py:90): 1 iff the distance was
  < success_distance at any update, including the one at reset; no STOP needed.
- PL: VLN-CE ``PathLength`` (measures.py:36): sum of *euclidean* distances between consecutive
  agent positions (the docstring there says geodesic; the code is euclidean).
- SPL: habitat-lab ``SPL`` (nav.py:547): SR * d0 / max(d0, PL) with d0 the DistanceToGoal at reset
  (not the episode's info.geodesic_distance, although the two normally agree).
- nDTW: VLN-CE ``NDTW`` (measures.py:237): the agent's locations start with the position at
  reset and get a new point only when the position differs exactly from the previous point
  (turns and blocked steps add nothing; a revisit later in the path is kept); DTW is fastdtw
  (FDTW=True, default radius) with euclidean pointwise cost against the reference, and
  nDTW = exp(-DTW / (len(reference) * 3.0)). The reference is the ground-truth file's
  ``locations`` (``{split}_gt.json.gz``), not the episode's sparse ``reference_path``; the
  caller passes whichever it has (habitat: gt locations).
- SDTW: VLN-CE ``SDTW`` (measures.py:295) = SR * nDTW.
- steps: VLN-CE ``StepsTaken`` (measures.py:135) counts every action, STOP included.

Choices made here:
- ``positions`` holds the agent position after reset and after every executed *movement*
  primitive (FORWARD/LEFT/RIGHT; STOP adds no entry), so steps = len(positions) - 1 + stopped.
- SPL when d0 == PL == 0 (started inside the goal and stopped at once) is SR (habitat would
  divide 0 by 0).
"""

from __future__ import annotations

import math
from typing import Callable, Iterable, Sequence

import numpy as np
from fastdtw import fastdtw

Vec = Sequence[float]

METRIC_KEYS = ("ne", "osr", "sr", "spl", "ndtw", "sdtw", "pl", "steps")


def _euclidean(a: Vec, b: Vec) -> float:
    return float(np.linalg.norm(np.asarray(b, dtype=float) - np.asarray(a, dtype=float)))


def path_length(positions: Sequence[Vec]) -> float:
    return sum(_euclidean(a, b) for a, b in zip(positions, positions[1:]))


def dedup_positions(positions: Iterable[Vec]) -> list[tuple[float, ...]]:
    """Drop a position equal to the one before it (exact comparison, as VLN-CE does)."""
    out: list[tuple[float, ...]] = []
    for p in positions:
        t = tuple(float(v) for v in p)
        if not out or t != out[-1]:
            out.append(t)
    return out


def ndtw(positions: Sequence[Vec], reference: Sequence[Vec], success_distance: float = 3.0) -> float:
    if len(reference) == 0:
        raise ValueError("nDTW needs a non-empty reference path")
    query = dedup_positions(positions)
    if not query:
        raise ValueError("nDTW needs at least the start position")
    distance, _ = fastdtw(query, [tuple(float(v) for v in r) for r in reference], dist=_euclidean)
    return float(math.exp(-distance / (len(reference) * success_distance)))


def vlnce_metrics(
    positions: Sequence[Vec],
    stopped: bool,
    distance_to_goal: Callable[[Vec], float],
    reference_path: Sequence[Vec],
    start_distance: float | None = None,
    success_distance: float = 3.0,
) -> dict[str, float]:
    """The metrics of one episode: ne osr sr spl ndtw sdtw pl steps (see the module docstring).

    positions: agent xyz after reset and after every executed movement primitive.
    stopped: STOP was executed (a budget timeout is not a stop).
    distance_to_goal: geodesic distance to the nearest goal (from the environment).
    reference_path: nDTW reference (VLN-CE: the gt file's ``locations``).
    start_distance: d0 for SPL; defaults to distance_to_goal(positions[0]).
    """
    if not positions:
        raise ValueError("vlnce_metrics needs at least the position after reset")
    distances = [float(distance_to_goal(p)) for p in positions]
    ne = distances[-1]
    sr = 1.0 if stopped and ne < success_distance else 0.0
    osr = 1.0 if any(d < success_distance for d in distances) else 0.0
    pl = path_length(positions)
    d0 = distances[0] if start_distance is None else float(start_distance)
    spl = sr if max(d0, pl) == 0 else sr * d0 / max(d0, pl)
    nd = ndtw(positions, reference_path, success_distance)
    return {
        "ne": ne,
        "osr": osr,
        "sr": sr,
        "spl": spl,
        "ndtw": nd,
        "sdtw": sr * nd,
        "pl": pl,
        "steps": float(len(positions) - 1 + int(bool(stopped))),
    }


def aggregate(records: Sequence[dict]) -> dict[str, float]:
    """Plain mean of every numeric key over the records that have it (bools count as 0/1)."""
    sums: dict[str, float] = {}
    counts: dict[str, int] = {}
    for rec in records:
        for key, value in rec.items():
            if isinstance(value, (int, float, np.integer, np.floating)):
                sums[key] = sums.get(key, 0.0) + float(value)
                counts[key] = counts.get(key, 0) + 1
    return {key: sums[key] / counts[key] for key in sums}
