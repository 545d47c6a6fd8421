"""Reading one camera image: wall colours, free floor, doorways and landmarks.

The camera looks horizontally, so the horizon row of the image is at the camera's height,
above every landmark: each column there shows a wall, and its colour says which room that
wall belongs to (a doorway shows the colour of the room behind it). Below the horizon the
wall meets the floor; the row of that edge gives the distance to the wall (pinhole model,
flat floor). All of it is done on a small copy of the image (about 320 px wide).
"""

from __future__ import annotations

import base64
import math
from dataclasses import dataclass
from functools import cached_property

import cv2
import numpy as np

from navharness.plugins.backbones.heuristic.appearance import LANDMARK_LOOKS, WALL_HUES, WHITE_MAX_S, hue_between

COLOURS = ["white", *WALL_HUES]  # wall colour classes; index -1 = no wall colour (dark)
WHITE = 0
ANALYSIS_WIDTH = 320
MIN_WIDTH = 64  # smaller images are enlarged first (the analysis needs a few rows of wall)
OBJECT_RADIUS = 0.4  # metres, about a landmark's footprint (the body adds its own 0.45)


def _signature_table(weak: bool) -> np.ndarray:
    """Lookup table [H, S // 4, V // 4] -> the pixel matches some landmark's signature:
    the saturated ones, or (weak) the dark brownish ones that floors can resemble."""
    h = np.arange(180)[:, None, None]
    sv = np.arange(0, 256, 4) + 2
    s, v = sv[None, :, None], sv[None, None, :]
    table = np.zeros((180, 64, 64), bool)
    for look in LANDMARK_LOOKS.values():
        if (look.colour in WEAK_COLOURS) == weak:
            table |= look.signature.matches(h, s, v)
    return table


def _likely_height(hsv: np.ndarray) -> float:
    """The tallest landmark whose signature a pixel colour fits (1.0 m if none does)."""
    h, s, v = (float(x) for x in hsv)
    heights = [look.height for look in LANDMARK_LOOKS.values() if look.signature.matches(h, s, v)]
    return max(heights) if heights else 1.0


WEAK_COLOURS = ("black", "brown")  # the chair and the desk: wooden floors have such pixels too
STRONG_TABLE, WEAK_TABLE = _signature_table(False), _signature_table(True)


@dataclass(frozen=True)
class Camera:
    hfov: float = 90.0  # degrees
    height: float = 1.25  # metres above the floor


def decode(data_url: str) -> np.ndarray | None:
    """A data URL's image as a small BGR array, or None if it is not a readable image."""
    try:
        raw = base64.b64decode(data_url.split(",", 1)[1] if "," in data_url else data_url)
    except (ValueError, TypeError):
        return None
    buf = np.frombuffer(raw, np.uint8)
    # JPEG can decode straight to half size, far cheaper than decoding then resizing.
    img = cv2.imdecode(buf, cv2.IMREAD_REDUCED_COLOR_2)
    if img is None or img.size == 0:
        return None
    if img.shape[1] < MIN_WIDTH:  # a small image: decode it whole, and blow it up if need be
        img = cv2.imdecode(buf, cv2.IMREAD_COLOR)
        if img.shape[1] < MIN_WIDTH:
            scale = MIN_WIDTH / img.shape[1]
            img = cv2.resize(img, (MIN_WIDTH, max(2, round(img.shape[0] * scale))), interpolation=cv2.INTER_NEAREST)
    if img.shape[1] > ANALYSIS_WIDTH * 1.5:
        h = round(img.shape[0] * ANALYSIS_WIDTH / img.shape[1])
        img = cv2.resize(img, (ANALYSIS_WIDTH, h), interpolation=cv2.INTER_AREA)
    return img


def classify_walls(hsv: np.ndarray) -> np.ndarray:
    """Wall colour class of each pixel (index into COLOURS, -1 for dark pixels)."""
    h, s, v = hsv[..., 0].astype(np.int16), hsv[..., 1], hsv[..., 2]
    out = np.full(h.shape, -1, np.int8)
    for k, (lo, hi) in enumerate(WALL_HUES.values(), start=1):
        out[hue_between(h, lo, hi)] = k
    out[s < WHITE_MAX_S] = WHITE
    out[v < 60] = -1
    out[(s < WHITE_MAX_S) & (v < 110)] = -1
    return out


@dataclass
class Blob:
    """A detected landmark: where it is in the image and how far."""

    name: str
    area: int
    left: int
    right: int
    top: int
    bottom: int
    bearing: float  # degrees, positive to the right
    distance: float  # metres to its near surface (forward depth)
    cut: bool  # touches the bottom edge: it is closer than the floor visible at the bottom


class View:
    def __init__(self, bgr: np.ndarray, camera: Camera = Camera()):
        self.bgr = bgr
        self.camera = camera
        self.h, self.w = bgr.shape[:2]
        self.f = (self.w / 2) / math.tan(math.radians(camera.hfov) / 2)
        self.horizon = self.h / 2  # continuous row coordinate of the horizon
        self.hsv = cv2.cvtColor(bgr, cv2.COLOR_BGR2HSV)
        self.remembered: list[tuple[float, float]] = []  # object centres from earlier views (x right, z ahead)

    # -- geometry ---------------------------------------------------------------------------
    def bearing(self, column: float) -> float:
        """Degrees from the optical axis of a (continuous) column, positive to the right."""
        return math.degrees(math.atan((column - self.w / 2) / self.f))

    def column(self, bearing: float) -> float:
        return self.w / 2 + self.f * math.tan(math.radians(bearing))

    def floor_depth(self, row: float) -> float:
        """Forward distance of the floor seen at a (continuous) row below the horizon."""
        return self.camera.height * self.f / max(row - self.horizon, 1e-3)

    @property
    def vfov(self) -> float:
        """Vertical field of view, degrees."""
        return 2 * math.degrees(math.atan(self.h / 2 / self.f))

    @property
    def nearest_floor(self) -> float:
        return self.floor_depth(self.h)

    # -- walls ------------------------------------------------------------------------------
    @cached_property
    def wall(self) -> np.ndarray:
        """Per column: the wall colour class seen just above the horizon (-1 unknown)."""
        top = int(self.horizon) - max(3, self.h // 30)
        band = classify_walls(self.hsv[top:int(self.horizon)])
        counts = np.stack([(band == k).sum(0) for k in range(len(COLOURS))])
        best = counts.argmax(0)
        return np.where(counts.max(0) * 2 > band.shape[0], best, -1).astype(np.int8)

    @cached_property
    def base(self) -> np.ndarray:
        """Per column: the first row below the horizon that is no longer that column's wall
        (the wall's foot, or something standing in front of it); h if the wall fills the
        column down to the bottom edge (it is nearer than `nearest_floor`)."""
        start = int(math.ceil(self.horizon))
        below = self.hsv[start:].astype(np.int16)
        ref = self.hsv[int(self.horizon) - 3:int(self.horizon)].astype(np.int16).mean(0)  # (w, 3)
        h, s, v = below[..., 0], below[..., 1], below[..., 2]
        dh = np.abs(h - ref[:, 0])
        dh = np.minimum(dh, 180 - dh)
        white = self.wall == WHITE
        same_colour = (dh <= 5) & (s >= 0.55 * ref[:, 1]) & (v >= 0.55 * ref[:, 2])
        same_white = (s < WHITE_MAX_S) & (np.abs(v - ref[:, 2]) <= np.maximum(18, 0.1 * ref[:, 2]))
        same = np.where(white, same_white, same_colour)
        changed = ~same[:-1] & ~same[1:]  # two rows in a row: not a speck of noise
        changed = np.vstack([changed, np.zeros((1, self.w), bool)])
        first = np.where(changed.any(0), changed.argmax(0), below.shape[0])
        return (first + start).astype(np.int32)

    @cached_property
    def depth(self) -> np.ndarray:
        """Per column: forward distance (m) to the wall, or whatever stands before it; columns
        whose wall reaches the bottom edge get `nearest_floor` (an upper bound)."""
        rows = np.minimum(self.base, self.h).astype(float)
        return self.camera.height * self.f / np.maximum(rows - self.horizon, 1e-3)

    def fraction(self, colour: int, lo: int = 0, hi: int | None = None) -> float:
        wall = self.wall[lo:hi]
        return float((wall == colour).mean()) if len(wall) else 0.0

    def runs(self, colour: int, min_width: int = 3) -> list[tuple[int, int]]:
        """Column runs [lo, hi) of one wall colour, widest first."""
        mask = np.concatenate([[False], self.wall == colour, [False]])
        edges = np.flatnonzero(mask[1:] != mask[:-1])
        spans = [(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2]) if b - a >= min_width]
        return sorted(spans, key=lambda r: r[0] - r[1])

    def dominant(self) -> int:
        """The wall colour covering the most columns (-1 if none)."""
        known = self.wall[self.wall >= 0]
        return int(np.bincount(known, minlength=len(COLOURS)).argmax()) if len(known) else -1

    def free_towards(self, bearing: float = 0.0, half_width: float = 0.45) -> float:
        """Metres the agent could walk after turning to `bearing` (degrees, right-positive):
        the nearest wall point inside the strip its body would sweep. A wall that reaches the
        bottom edge straight ahead of that strip counts as within reach (its distance is
        unknown, only that it is nearer than `nearest_floor`)."""
        u = (math.sin(math.radians(bearing)), math.cos(math.radians(bearing)))
        tan = (np.arange(self.w) + 0.5 - self.w / 2) / self.f
        z = self.depth.copy()
        seen = self.base < self.h
        for left, right, depth in self.obstacles:  # things standing on the floor
            if depth is None:
                seen[left:right] = False
            else:
                z[left:right] = np.minimum(z[left:right], depth)
        x = z * tan
        along = x * u[0] + z * u[1]
        lateral = np.abs(x * u[1] - z * u[0])
        hits = along[seen & (lateral <= half_width) & (along > 0)]
        free = float(hits.min()) if len(hits) else 30.0
        for px, pz in self.remembered:  # objects seen before, now perhaps out of view
            along_p = px * u[0] + pz * u[1]
            if along_p > 0 and abs(px * u[1] - pz * u[0]) <= half_width + OBJECT_RADIUS:
                free = min(free, max(0.0, along_p - OBJECT_RADIUS))
        rel = np.degrees(np.arctan(tan)) - bearing
        near_ahead = ~seen & (np.abs(np.tan(np.radians(rel))) * self.nearest_floor <= half_width)
        if near_ahead.any():
            free = min(free, half_width)
        return free

    def free_ahead(self) -> float:
        return self.free_towards(0.0)

    def object_points(self) -> list[tuple[float, float]]:
        """Centres of the objects in view, in metres (x right, z ahead)."""
        out = []
        for left, right, depth in self.obstacles:
            if depth is not None:
                t = ((left + right) / 2 - self.w / 2) / self.f
                out.append((depth * t, depth + OBJECT_RADIUS * 0.7))
        return out

    @cached_property
    def obstacles(self) -> list[tuple[int, int, float | None]]:
        """Objects standing on the floor (anything with a landmark's colours) as column spans
        [left, right) with the forward distance of their foot (None: nearer than the floor
        visible at the bottom edge)."""
        top_row = int(self.horizon)
        hsv = self.hsv[top_row:]
        index = (hsv[..., 0], hsv[..., 1] >> 2, hsv[..., 2] >> 2)
        out = []
        for table, weak in ((STRONG_TABLE, False), (WEAK_TABLE, True)):
            out += self._objects(table[index].astype(np.uint8), top_row, weak)
        return out

    def _objects(self, mask: np.ndarray, top_row: int, weak: bool) -> list[tuple[int, int, float | None]]:
        n, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
        out = []
        for i in sorted(range(1, n), key=lambda i: -stats[i, cv2.CC_STAT_AREA])[:6]:
            x, y, bw, bh, area = (int(t) for t in stats[i])
            if area < 25 * (self.w / 320) ** 2 or bh < 3:
                continue
            tops = (labels[:, x:x + bw] == i).argmax(0) + top_row
            if not self._stands(tops, x):
                continue
            if weak and np.mean(np.abs(tops - self.base[x:x + bw]) <= 3) < 0.5:
                continue  # dark patches lying on the floor, not something hiding a wall's foot
            bottom = y + bh + top_row
            if bottom < self.h - 1:
                depth = self.floor_depth(bottom)
            elif y > 0:  # its foot is below the view: judge by its top and what it looks like
                pixels = self.hsv[top_row:][labels == i]
                height = _likely_height(np.median(pixels, axis=0))
                depth = max(0.3, (self.camera.height - height) * self.f / max(y, 1) - 0.3) if height < self.camera.height else 0.3
            else:
                depth = None
            at_edge = x <= 0 or x + bw >= self.w
            if depth is not None and not at_edge and bw < 0.25 * 0.5 * self.f / depth:
                continue  # far too narrow for an object at that distance: a speck of floor
            out.append((x, x + bw, depth))
        return out

    # -- landmarks --------------------------------------------------------------------------
    def find(self, name: str) -> Blob | None:
        """The landmark `name` if it is in view: the largest blob of its colour signature that
        stands on the floor (entirely below the horizon, tall enough for its distance)."""
        look = LANDMARK_LOOKS.get(name)
        if look is None:
            return None
        sig = look.signature
        top_row = int(self.horizon) - (0 if look.height < self.camera.height else self.h // 8)
        hsv = self.hsv[top_row:]
        mask = sig.matches(hsv[..., 0].astype(np.int16), hsv[..., 1], hsv[..., 2]).astype(np.uint8)
        mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, np.ones((3, 3), np.uint8))
        n, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
        order = sorted(range(1, n), key=lambda i: -stats[i, cv2.CC_STAT_AREA])[:6]
        for i in order:
            x, y, bw, bh, area = (int(t) for t in stats[i])
            top, bottom = y + top_row, y + bh + top_row
            if area < 10 or bh < 3:
                continue
            if look.height < self.camera.height and top <= self.horizon - 1:
                continue  # reaches above the camera's height: part of a wall
            tops = (labels[:, x:x + bw] == i).argmax(0) + top_row  # per column: the blob's top row
            if not self._stands(tops, x):
                continue
            blob = self._blob(name, area, x, x + bw, top, bottom)
            if blob is not None:
                return blob  # the largest plausible one
        return None

    def _stands(self, tops: np.ndarray, left: int) -> bool:
        """A blob is an object standing before a wall, not a piece of that wall: scanning down
        from the horizon, a column first meets its wall and then whatever stands in front of
        the wall's foot, so the blob's top must not lie inside the wall above that point."""
        base = self.base[left:left + len(tops)]
        return bool(np.mean(tops >= base - 2) >= 0.6)

    def _blob(self, name: str, area: int, left: int, right: int, top: int, bottom: int) -> Blob | None:
        look = LANDMARK_LOOKS[name]
        cut = bottom >= self.h - 1
        above = self.camera.height - look.height  # metres from the camera down to its top
        if cut:
            # A near object is big in the image: small specks at the bottom edge are floor.
            if area < 150 * (self.w / 320) ** 2 or right - left < self.w / 20:
                return None
            if above <= 0 or top <= self.horizon:
                distance = self.nearest_floor * 0.8
            else:  # the top edge seen is the object's far side, about a radius behind its front
                distance = max(0.3, above * self.f / (top - self.horizon) - look.radius)
        else:
            distance = self.floor_depth(bottom)
            # Standing objects: the top edge must match the known height at that distance.
            expected = bottom - self.horizon - above * self.f / distance  # pixels tall
            if look.signature.whole and expected > 4 and not 0.45 * expected <= bottom - top <= 1.6 * expected + 2:
                return None
        # A blob must cover a fair part of its box (floor tiles and edges are thin), and be about
        # as wide as the object is at that distance (unless the image edge cuts it).
        if area < 0.2 * (right - left) * (bottom - top):
            return None
        at_edge = left <= 0 or right >= self.w
        if not at_edge and right - left < 0.3 * 2 * look.radius * self.f / max(distance, 0.3):
            return None
        behind = self.wall[left:right]
        if at_edge and len(behind) and COLOURS[np.bincount(behind + 1).argmax() - 1] == look.colour:
            return None  # cut by the edge, on a wall of its own colour: likely that wall
        centre = (left + right) / 2
        return Blob(name, area, left, right, top, bottom, self.bearing(centre), distance, cut)
