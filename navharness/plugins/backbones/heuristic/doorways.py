"""Doorways: where another room's colour shows at the horizon, and where the gap is.

A doorway is a gap in the wall of the room the agent is in; through it the horizon shows the
walls of the room behind. Its jambs are located on the wall that holds it, found where that
wall meets the floor beside the gap (on the nearer side: the farther side can be another wall
seen past the far jamb). Points are metres in the agent's frame: x to the right, z forward.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from navharness.plugins.backbones.heuristic.vision import View


@dataclass
class Opening:
    """A run of columns showing another room's walls: a doorway, seen from this side.

    Points are metres in the agent's frame: x to the right, z forward."""

    colour: int
    left: int  # columns [left, right)
    right: int
    bearing: float  # degrees, of the run's centre
    jambs: tuple[tuple[float, float] | None, tuple[float, float] | None]  # left and right edge
    clipped: bool  # the run touches the image border

    @property
    def centre(self) -> tuple[float, float] | None:
        a, b = self.jambs
        if a is None or b is None:
            return None
        return ((a[0] + b[0]) / 2, (a[1] + b[1]) / 2)

    @property
    def normal(self) -> tuple[float, float] | None:
        """Unit vector through the doorway, pointing away from the agent."""
        a, b = self.jambs
        if a is None or b is None:
            return None
        dx, dz = b[0] - a[0], b[1] - a[1]
        n = math.hypot(dx, dz) or 1.0
        nx, nz = dz / n, -dx / n
        c = self.centre
        if nx * c[0] + nz * c[1] < 0:
            nx, nz = -nx, -nz
        return nx, nz


DOOR_WIDTH = 1.3  # metres, typical (doorways are 1.15-1.4 m wide)


class WallLine(NamedTuple):
    point: tuple[float, float]  # a point on the wall's foot
    direction: tuple[float, float]  # unit vector along it
    depth: float  # forward distance where the fit started (next to the doorway)


def openings(view: View, colour: int, here: int = -1, min_width: int = 2) -> list[Opening]:
    """Runs of `colour` at the horizon, widest first, with their jambs located on the wall
    that holds the doorway: the wall beside the run on its nearer side (the farther side can
    be a different wall, seen past the far jamb). With `here`, the colour of the room the
    agent is in, a run grows over whatever else is seen through the same gap in its walls."""
    out = []
    for lo, hi in view.runs(colour, min_width):
        if here >= 0:
            while lo > 0 and view.wall[lo - 1] not in (here, -1):
                lo -= 1
            while hi < view.w and view.wall[hi] not in (here, -1):
                hi += 1
        sides = [(lo, -1), (hi - 1, +1)]  # (edge column inside the run, outward direction)
        lines = [_wall_line(view, edge + step, step) for edge, step in sides]
        inside = view.depth[lo:hi][view.base[lo:hi] < view.h]
        beyond = float(np.median(inside)) if len(inside) else view.nearest_floor
        # The wall holding the doorway is nearer than what is seen through it.
        known = [(line, edge, step) for line, (edge, step) in zip(lines, sides)
                 if line is not None and line.depth < beyond - 0.3]
        jambs: list[tuple[float, float] | None] = [None, None]
        if known:
            line, edge, step = min(known, key=lambda k: k[0].depth)  # the nearer wall
            boundary = edge + (1 if step > 0 else 0)  # the column boundary between run and wall
            near = _ray_meets_line(view, boundary, line)
            if near is not None:
                far = _along_line(near, line, DOOR_WIDTH, toward=view.bearing((lo + hi) / 2) - view.bearing(boundary))
                jambs = [near, far] if step < 0 else [far, near]
        out.append(Opening(colour, lo, hi, view.bearing((lo + hi) / 2), (jambs[0], jambs[1]), lo == 0 or hi >= view.w))
    return out


def _wall_line(view: View, start: int, step: int) -> WallLine | None:
    """The wall whose foot runs from column `start` outward, fitted to its foot points until
    a corner or a jump; None if not enough of it is seen."""
    if not 0 <= start < view.w or view.base[start] >= view.h:
        return None
    colour = view.wall[start]
    pts = []
    c, prev = start, None
    while 0 <= c < view.w and len(pts) < 40 and view.wall[c] == colour and view.base[c] < view.h:
        z = float(view.depth[c])
        if prev is not None and abs(z - prev) > 0.12 * prev + 0.05:
            break
        pts.append((z * (c + 0.5 - view.w / 2) / view.f, z))
        prev, c = z, c + step
    if len(pts) < 4:
        return None
    a = np.asarray(pts)
    mean = a.mean(0)
    _, _, vt = np.linalg.svd(a - mean)
    d = vt[0] / np.linalg.norm(vt[0])
    return WallLine((float(mean[0]), float(mean[1])), (float(d[0]), float(d[1])), pts[0][1])


def _ray_meets_line(view: View, column: float, line: WallLine) -> tuple[float, float] | None:
    """Where the ray through a (continuous) column meets the wall line."""
    (px, pz), (dx, dz) = line.point, line.direction
    rx, rz = (column - view.w / 2) / view.f, 1.0
    den = rx * dz - rz * dx
    if abs(den) < 1e-6:
        return None
    t = (px * dz - pz * dx) / den  # the ray point t * (rx, rz) lies on the line
    return (t * rx, t * rz) if t > 0.2 else None


def _along_line(point: tuple[float, float], line: WallLine, distance: float, toward: float) -> tuple[float, float]:
    """The point `distance` along the wall line from `point`, on the side of the run (the
    side whose bearing differs from the boundary's in the sign of `toward`)."""
    dx, dz = line.direction
    for sign in (1.0, -1.0):
        q = (point[0] + sign * dx * distance, point[1] + sign * dz * distance)
        change = math.degrees(math.atan2(q[0], q[1]) - math.atan2(point[0], point[1]))
        if change * toward > 0:
            return q
    return (point[0] + dx * distance, point[1] + dz * distance)
