"""Top-down map of an episode: rooms, walls, landmarks, reference path, agent path, goal radius."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Sequence

import cv2
import numpy as np

from navharness.plugins.envs.embedded.house import LANDMARKS, ROOM_STYLES, House
from navharness.plugins.envs.embedded.oracle import quaternion_to_heading
from navharness.types import Episode

_LANDMARK_BGR = {"red": (40, 40, 230), "orange": (20, 140, 250), "yellow": (20, 210, 240), "green": (40, 170, 40),
                 "blue": (200, 80, 30), "purple": (170, 50, 130), "black": (30, 30, 30), "brown": (40, 80, 140)}


def render_topdown(source: Any, episode: Episode | None = None, agent_positions: Sequence[Sequence[float]] | None = None,
                   path: str | Path | None = None, scale: float = 40.0, margin: float = 0.6) -> bytes:
    """PNG bytes of the map; also written to `path` if given.

    source: a House, or an episode env (anything with `.house` and `.episode`, e.g. an
    EmbeddedEpisodeEnv; its poses are drawn when agent_positions is None).
    agent_positions: [x, y, z] (or [x, z]) points of the agent's trajectory.
    """
    house: House = source if isinstance(source, House) else source.house
    if episode is None and not isinstance(source, House):
        episode = source.episode
    if agent_positions is None and hasattr(source, "poses"):
        agent_positions = [p.position for p in source.poses()]

    x0, x1, z0, z1 = house.bounds
    w, h = int((x1 - x0 + 2 * margin) * scale), int((z1 - z0 + 2 * margin) * scale)
    img = np.full((h, w, 3), 255, np.uint8)

    def px(x: float, z: float) -> tuple[int, int]:
        return int(round((x - x0 + margin) * scale)), int(round((z - z0 + margin) * scale))

    for r in house.rooms:
        rgb = ROOM_STYLES[r.type].map_rgb
        cv2.rectangle(img, px(r.x0, r.z0), px(r.x1, r.z1), rgb[::-1], -1)
    for a, b in house.wall_segments():
        cv2.line(img, px(*a), px(*b), (40, 40, 40), 3, cv2.LINE_AA)
    for r in house.rooms:
        cv2.putText(img, r.type, px(r.x0 + 0.15, r.z0 + 0.4), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (60, 60, 60), 1, cv2.LINE_AA)
    for lm in house.landmarks:
        c = px(lm.x, lm.z)
        cv2.circle(img, c, max(2, int(lm.radius * scale)), _LANDMARK_BGR[LANDMARKS[lm.name].colour], -1, cv2.LINE_AA)
        cv2.putText(img, lm.name, (c[0] + 6, c[1] - 6), cv2.FONT_HERSHEY_SIMPLEX, 0.35, (20, 20, 20), 1, cv2.LINE_AA)

    if episode is not None:
        goal = episode.goals[0]["position"]
        radius = float(episode.goals[0].get("radius", 3.0))
        gc = px(goal[0], goal[2])
        _dashed_circle(img, gc, int(radius * scale), (0, 140, 0))
        ref = np.array([px(p[0], p[2]) for p in episode.reference_path], np.int32)
        cv2.polylines(img, [ref], False, (220, 120, 0), 2, cv2.LINE_AA)
        for p in ref:
            cv2.circle(img, tuple(int(v) for v in p), 3, (220, 120, 0), -1)
        sx, _, sz = episode.start_position
        s = px(sx, sz)
        hd = quaternion_to_heading(episode.start_rotation)
        tip = px(sx + 0.6 * math.cos(hd), sz - 0.6 * math.sin(hd))
        cv2.circle(img, s, 7, (0, 170, 0), -1, cv2.LINE_AA)
        cv2.arrowedLine(img, s, tip, (0, 100, 0), 2, cv2.LINE_AA, tipLength=0.35)
        cv2.drawMarker(img, gc, (0, 0, 200), cv2.MARKER_STAR, 18, 2)
    if agent_positions:
        pts = np.array([px(p[0], p[-1]) for p in agent_positions], np.int32)
        cv2.polylines(img, [pts], False, (30, 30, 220), 2, cv2.LINE_AA)
        cv2.circle(img, tuple(int(v) for v in pts[-1]), 5, (30, 30, 220), -1, cv2.LINE_AA)

    ok, png = cv2.imencode(".png", img)
    data = png.tobytes()
    if path is not None:
        Path(path).write_bytes(data)
    return data


def _dashed_circle(img: np.ndarray, centre: tuple[int, int], radius: int, bgr: tuple[int, int, int]) -> None:
    for k in range(0, 360, 12):
        cv2.ellipse(img, centre, (radius, radius), 0, k, k + 7, bgr, 2, cv2.LINE_AA)
