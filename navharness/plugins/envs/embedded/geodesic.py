"""Geodesic distances in a house's free space, agent radius included.

The free space is the floor minus every wall and landmark inflated by the agent radius, so its
boundary is made of capsules (walls) and discs (landmarks). Shortest paths in it are straight
lines that bend only around the rounded ends of walls (door jambs) and around landmarks. We put
a ring of nodes just outside each such circle (a circumscribed polygon, so the chords between
neighbouring nodes stay clear), join every pair of nodes that see each other, and run Dijkstra
from the goal once per episode. The distance from any point p is then

    D(p) = min over nodes v visible from p of |p - v| + D(v)   (or |p - goal| if visible),

found by checking candidates in increasing order of that sum: the first visible one is the
minimum. Up to the polygon approximation (a few cm per bend) this is the exact geodesic, and
D(p) >= |p - goal| always holds.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from navharness.plugins.envs.embedded.house import AGENT_RADIUS, House

EPS = 1e-6
_CHUNK = 4096  # segment pairs per vectorised visibility check


def _pt_seg_d2(px, pz, ax, az, bx, bz):
    """Squared distance from points p to segments ab (component arrays, broadcasting)."""
    abx, abz = bx - ax, bz - az
    t = np.clip(((px - ax) * abx + (pz - az) * abz) / np.maximum(abx * abx + abz * abz, 1e-12), 0.0, 1.0)
    dx, dz = px - (ax + t * abx), pz - (az + t * abz)
    return dx * dx + dz * dz


def _seg_seg_d2(px, pz, qx, qz, ax, az, bx, bz):
    """Squared minimum distance between segments pq and ab (0 when they cross)."""
    d = np.minimum(np.minimum(_pt_seg_d2(px, pz, ax, az, bx, bz), _pt_seg_d2(qx, qz, ax, az, bx, bz)),
                   np.minimum(_pt_seg_d2(ax, az, px, pz, qx, qz), _pt_seg_d2(bx, bz, px, pz, qx, qz)))
    c1 = (bx - ax) * (pz - az) - (bz - az) * (px - ax)
    c2 = (bx - ax) * (qz - az) - (bz - az) * (qx - ax)
    c3 = (qx - px) * (az - pz) - (qz - pz) * (ax - px)
    c4 = (qx - px) * (bz - pz) - (qz - pz) * (bx - px)
    return np.where((c1 * c2 < 0) & (c3 * c4 < 0), 0.0, d)


class Geodesic:
    """The visibility graph of one house (built once per house, shared by its episodes)."""

    def __init__(self, house: House, agent_radius: float = AGENT_RADIUS, ring: int = 12, margin: float = 0.03):
        self.house = house
        self.radius = agent_radius
        self.walls = house.wall_segments()
        self.discs = np.array([[l.x, l.z, l.radius + agent_radius] for l in house.landmarks], float).reshape(-1, 3)

        angles = 2 * math.pi * np.arange(ring) / ring
        unit = np.stack([np.cos(angles), np.sin(angles)], 1)
        grow = 1.0 / math.cos(math.pi / ring)  # circumscribe the inflated circle
        centres = np.unique(self.walls.reshape(-1, 2).round(6), axis=0)
        rings = [c + unit * (agent_radius + margin) * grow for c in centres]
        rings += [d[:2] + unit * (d[2] + margin) * grow for d in self.discs]
        cand = np.concatenate(rings) if rings else np.zeros((0, 2))
        keep = [i for i, (x, z) in enumerate(cand) if house.room_at(x, z) is not None and self._point_clear(x, z, margin / 2)]
        self.nodes = cand[keep]

        m = len(self.nodes)
        self.weights = np.full((m, m), np.inf)
        ii, jj = np.triu_indices(m, 1)
        vis = self.clear(self.nodes[ii], self.nodes[jj])
        dist = np.linalg.norm(self.nodes[ii] - self.nodes[jj], axis=1)
        self.weights[ii[vis], jj[vis]] = dist[vis]
        self.weights[jj[vis], ii[vis]] = dist[vis]

    def _point_clear(self, x: float, z: float, slack: float = 0.0) -> bool:
        if len(self.walls):
            w = self.walls
            if _pt_seg_d2(x, z, w[:, 0, 0], w[:, 0, 1], w[:, 1, 0], w[:, 1, 1]).min() < (self.radius + slack) ** 2:
                return False
        return not (len(self.discs) and (np.hypot(self.discs[:, 0] - x, self.discs[:, 1] - z) < self.discs[:, 2] + slack).any())

    def clear(self, p: np.ndarray, q: np.ndarray) -> np.ndarray:
        """(K, 2), (K, 2) -> (K,) bool: can the agent slide from p straight to q without touching anything?"""
        p, q = np.atleast_2d(p).astype(float), np.atleast_2d(q).astype(float)
        out = np.ones(len(p), bool)
        w, c = self.walls, self.discs
        r2 = (self.radius - EPS) ** 2
        for s in range(0, len(p), _CHUNK):
            px, pz = p[s:s + _CHUNK, :1], p[s:s + _CHUNK, 1:]
            qx, qz = q[s:s + _CHUNK, :1], q[s:s + _CHUNK, 1:]
            ok = np.ones(len(px), bool)
            if len(w):
                ok &= (_seg_seg_d2(px, pz, qx, qz, w[None, :, 0, 0], w[None, :, 0, 1], w[None, :, 1, 0], w[None, :, 1, 1]) >= r2).all(1)
            if len(c):
                ok &= (_pt_seg_d2(c[None, :, 0], c[None, :, 1], px, pz, qx, qz) >= (c[None, :, 2] - EPS) ** 2).all(1)
            out[s:s + _CHUNK] = ok
        return out

    def field(self, goals: Sequence[Sequence[float]]) -> "GoalField":
        return GoalField(self, goals)

    def connected(self) -> bool:
        """Every node reaches every other (the free space is one piece)."""
        if len(self.nodes) == 0:
            return True
        f = GoalField(self, [self.nodes[0]])
        return bool(np.isfinite(f.node_dist).all())


class GoalField:
    """Distances to the nearest of a set of goals (x, z or x, y, z), from Dijkstra on the graph."""

    def __init__(self, geo: Geodesic, goals: Sequence[Sequence[float]]):
        self.geo = geo
        self.goals = np.array([[g[0], g[-1]] for g in goals], float)
        m = len(geo.nodes)
        dist = np.full(m, np.inf)
        parent = np.full(m, -1)  # next node towards the goal; -1 - k means goal k directly
        for k, g in enumerate(self.goals):
            if m == 0:
                break
            vis = geo.clear(np.repeat(g[None], m, 0), geo.nodes)
            d = np.where(vis, np.linalg.norm(geo.nodes - g, axis=1), np.inf)
            better = d < dist
            dist[better], parent[better] = d[better], -1 - k
        done = np.zeros(m, bool)
        for _ in range(m):
            open_ = np.where(done, np.inf, dist)
            i = int(np.argmin(open_)) if m else 0
            if not np.isfinite(open_[i]):
                break
            done[i] = True
            nd = dist[i] + geo.weights[i]
            better = (nd < dist) & ~done
            dist[better], parent[better] = nd[better], i
        self.node_dist, self.parent = dist, parent
        # Candidates for a query: the goals themselves (distance 0), then the reachable nodes.
        reach = np.flatnonzero(np.isfinite(dist))
        self._cand_pts = np.concatenate([self.goals, geo.nodes[reach]])
        self._cand_d = np.concatenate([np.zeros(len(self.goals)), dist[reach]])
        self._cand_id = np.concatenate([-1 - np.arange(len(self.goals)), reach])
        self._cache: dict[tuple[float, float], tuple[float, int]] = {}

    def _query(self, x: float, z: float) -> tuple[float, int]:
        key = (round(x, 6), round(z, 6))
        hit = self._cache.get(key)
        if hit is not None:
            return hit
        p = np.array([x, z])
        total = np.linalg.norm(self._cand_pts - p, axis=1) + self._cand_d
        order = np.argsort(total, kind="stable")
        result = (math.inf, -1_000_000)
        start, size = 0, 8
        while start < len(order):  # growing chunks: the answer is usually among the first few
            chunk = order[start:start + size]
            vis = self.geo.clear(np.repeat(p[None], len(chunk), 0), self._cand_pts[chunk])
            if vis.any():
                k = chunk[int(np.argmax(vis))]
                result = (float(total[k]), int(self._cand_id[k]))
                break
            start, size = start + size, size * 4
        if len(self._cache) > 200_000:
            self._cache.clear()
        self._cache[key] = result
        return result

    def lower_bound(self, points: np.ndarray) -> np.ndarray:
        """(P, 2) -> (P,) cheap bounds D(p) >= min over candidates of |p - v| + D(v), visibility ignored
        (usually equal to D: the best candidate is mostly in sight)."""
        pts = np.asarray(points, float)
        return (np.linalg.norm(pts[:, None] - self._cand_pts[None], axis=2) + self._cand_d[None]).min(1)

    def distance(self, position: Sequence[float]) -> float:
        """Geodesic distance from [x, y, z] (or [x, z]) to the nearest goal; inf if unreachable."""
        return self._query(float(position[0]), float(position[-1]))[0]

    def _point(self, ident: int) -> np.ndarray:
        return self.goals[-1 - ident] if ident < 0 else self.geo.nodes[ident]

    def path(self, position: Sequence[float]) -> list[tuple[float, float]]:
        """The shortest path [p, ..., goal] as (x, z) points; [p] alone if unreachable."""
        x, z = float(position[0]), float(position[-1])
        d, ident = self._query(x, z)
        out = [(x, z)]
        if not math.isfinite(d):
            return out
        while True:
            pt = self._point(ident)
            out.append((float(pt[0]), float(pt[1])))
            if ident < 0:
                return out
            ident = int(self.parent[ident])

    def waypoint(self, position: Sequence[float], skip: float = 0.1) -> tuple[np.ndarray, float] | None:
        """The next bend of the shortest path (at least `skip` away) and the distance left from it."""
        x, z = float(position[0]), float(position[-1])
        d, ident = self._query(x, z)
        if not math.isfinite(d):
            return None
        p = np.array([x, z])
        while ident >= 0 and np.linalg.norm(self.geo.nodes[ident] - p) < skip:
            ident = int(self.parent[ident])
        pt = self._point(ident)
        rest = 0.0 if ident < 0 else float(self.node_dist[ident])
        return pt, rest


def path_length(points: Sequence[Sequence[float]]) -> float:
    return float(sum(math.dist(a, b) for a, b in zip(points, points[1:])))
