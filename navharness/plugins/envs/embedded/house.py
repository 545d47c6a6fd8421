"""Procedural multi-room houses as plain geometry (no GL).

The same `House` drives everything: MiniWorld rendering (world.py), collision, the geodesic
(geodesic.py), the instructions and the top-down map. Coordinates are MiniWorld's: x and z on
the floor, y up, floor at y = 0. A house is a row of rooms north of a long hallway and a row
south of it (z grows southwards), optionally with an end room at the east end; rooms are axis-
aligned rectangles with zero-thickness shared walls, joined by doorways.

Every room type has its own wall colour and floor texture, and every landmark in a house has a
colour class no other landmark of that house has, so a colour detector can tell them apart.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

AGENT_RADIUS = 0.4  # MiniWorld's Agent.radius (bot_radius default)
WALL_HEIGHT = 2.74  # MiniWorld's default
DOOR_HEIGHT = 2.2  # doorways have a lintel above this


@dataclass(frozen=True)
class RoomStyle:
    wall_tex: str  # MiniWorld texture name
    wall_tint: tuple[float, float, float]  # multiplied into the texture (GL_MODULATE)
    wall_colour: str  # the word instructions use for the walls
    floor_tex: str
    floor_tint: tuple[float, float, float]
    floor: str  # how instructions describe the floor
    map_rgb: tuple[int, int, int]  # fill colour on the top-down map


# Wall hues are spaced around the colour wheel; the hallway is the only near-white room.
ROOM_STYLES: dict[str, RoomStyle] = {
    "hallway": RoomStyle("drywall", (0.95, 0.95, 0.92), "white", "concrete", (1.0, 1.0, 1.0), "a grey concrete floor", (225, 225, 220)),
    "kitchen": RoomStyle("white", (1.0, 0.85, 0.2), "yellow", "floor_tiles_bw", (1.0, 1.0, 1.0), "a black and white checkered floor", (250, 230, 120)),
    "living room": RoomStyle("white", (0.35, 0.8, 0.3), "green", "wood_planks", (1.0, 1.0, 1.0), "a dark wooden floor", (150, 215, 140)),
    "bedroom": RoomStyle("white", (0.3, 0.45, 1.0), "blue", "wood", (1.0, 1.0, 1.0), "a light wooden floor", (150, 170, 250)),
    "bathroom": RoomStyle("white", (0.25, 0.85, 0.85), "turquoise", "marble", (1.0, 1.0, 1.0), "a white marble floor", (150, 225, 225)),
    "office": RoomStyle("white", (0.6, 0.35, 0.9), "purple", "concrete_tiles", (1.0, 1.0, 1.0), "a grey tiled floor", (195, 165, 235)),
    "dining room": RoomStyle("white", (0.95, 0.3, 0.25), "red", "wood", (0.85, 0.6, 0.45), "a reddish wooden floor", (240, 150, 140)),
    "laundry room": RoomStyle("white", (1.0, 0.45, 0.8), "pink", "ceiling_tiles", (1.0, 1.0, 1.0), "a white tiled floor", (250, 175, 220)),
    "storage room": RoomStyle("cardboard", (1.0, 1.0, 1.0), "brown", "asphalt", (1.0, 1.0, 1.0), "a dark grey floor", (205, 175, 130)),
}
ROOM_TYPES = [t for t in ROOM_STYLES if t != "hallway"]
CEILING_TEX = "ceiling_tiles"


@dataclass(frozen=True)
class LandmarkStyle:
    mesh: str | None  # MiniWorld mesh name, or None for a Box
    box_colour: str | None  # MiniWorld COLORS name for a Box
    height: float
    radius: float  # collision radius; for meshes MiniWorld's MeshEnt radius at this height
    colour: str  # colour class: unique per house
    looks: str  # a short visual description (documentation, rxr instructions)


BOX_SIZE = 0.7
_BOX_RADIUS = math.sqrt(2 * BOX_SIZE**2) / 2  # MiniWorld's Box.radius

LANDMARKS: dict[str, LandmarkStyle] = {
    "red ball": LandmarkStyle("ball_red", None, 0.6, 0.4252, "red", "a shiny red ball"),
    "red box": LandmarkStyle(None, "red", BOX_SIZE, _BOX_RADIUS, "red", "a red cube"),
    "first aid kit": LandmarkStyle("medkit", None, 0.5, 0.3156, "red", "a small red first aid case"),
    "traffic cone": LandmarkStyle("cone", None, 0.8, 0.3589, "orange", "an orange and white traffic cone on a black base"),
    "rubber duck": LandmarkStyle("duckie", None, 0.6, 0.4018, "yellow", "a big yellow rubber duck"),
    "yellow ball": LandmarkStyle("ball_yellow", None, 0.6, 0.4252, "yellow", "a shiny yellow ball"),
    "yellow box": LandmarkStyle(None, "yellow", BOX_SIZE, _BOX_RADIUS, "yellow", "a yellow cube"),
    "green ball": LandmarkStyle("ball_green", None, 0.6, 0.4252, "green", "a shiny green ball"),
    "green box": LandmarkStyle(None, "green", BOX_SIZE, _BOX_RADIUS, "green", "a green cube"),
    "pine tree": LandmarkStyle("tree_pine", None, 1.4, 0.5605, "green", "a small dark green pine tree"),
    "blue ball": LandmarkStyle("ball_blue", None, 0.6, 0.4252, "blue", "a shiny blue ball"),
    "blue box": LandmarkStyle(None, "blue", BOX_SIZE, _BOX_RADIUS, "blue", "a blue cube"),
    "barrel": LandmarkStyle("barrel", None, 1.0, 0.4895, "blue", "a greyish-blue metal barrel"),
    "purple ball": LandmarkStyle("ball_purple", None, 0.6, 0.4252, "purple", "a shiny purple ball"),
    "purple box": LandmarkStyle(None, "purple", BOX_SIZE, _BOX_RADIUS, "purple", "a purple cube"),
    "swivel chair": LandmarkStyle("office_chair", None, 1.0, 0.4225, "black", "a dark grey swivel chair on wheels"),
    "desk": LandmarkStyle("office_desk", None, 0.8, 0.4689, "brown", "a dark brown wooden desk with shelves"),
}


@dataclass
class Room:
    index: int
    type: str
    x0: float
    x1: float
    z0: float
    z1: float

    @property
    def centre(self) -> tuple[float, float]:
        return ((self.x0 + self.x1) / 2, (self.z0 + self.z1) / 2)

    def contains(self, x: float, z: float, tol: float = 0.0) -> bool:
        return self.x0 - tol <= x <= self.x1 + tol and self.z0 - tol <= z <= self.z1 + tol

    def inner_distance(self, x: float, z: float) -> float:
        """Distance to the nearest wall line, negative outside."""
        return min(x - self.x0, self.x1 - x, z - self.z0, self.z1 - z)


@dataclass
class Door:
    """A doorway in the wall between rooms a and b.

    axis "x": the wall runs along x at z = line, the opening spans x in [lo, hi];
    axis "z": the wall runs along z at x = line, the opening spans z in [lo, hi].
    """

    a: int
    b: int
    axis: str
    line: float
    lo: float
    hi: float

    @property
    def centre(self) -> tuple[float, float]:
        mid = (self.lo + self.hi) / 2
        return (mid, self.line) if self.axis == "x" else (self.line, mid)

    @property
    def width(self) -> float:
        return self.hi - self.lo


@dataclass
class Landmark:
    name: str
    room: int
    x: float
    z: float
    dir: float  # yaw in radians (MiniWorld's Entity.dir)

    @property
    def style(self) -> LandmarkStyle:
        return LANDMARKS[self.name]

    @property
    def radius(self) -> float:
        return LANDMARKS[self.name].radius


@dataclass
class House:
    house_id: str
    kind: str
    seed: int
    rooms: list[Room]
    doors: list[Door]
    landmarks: list[Landmark] = field(default_factory=list)
    _walls: np.ndarray | None = field(default=None, repr=False, compare=False)
    _grids: dict = field(default_factory=dict, repr=False, compare=False)

    # -- serialisation -------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        return {
            "house_id": self.house_id,
            "kind": self.kind,
            "seed": self.seed,
            "rooms": [asdict(r) for r in self.rooms],
            "doors": [asdict(d) for d in self.doors],
            "landmarks": [asdict(l) for l in self.landmarks],
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "House":
        return cls(
            d["house_id"], d["kind"], int(d["seed"]),
            [Room(**r) for r in d["rooms"]], [Door(**x) for x in d["doors"]],
            [Landmark(**l) for l in d["landmarks"]],
        )

    # -- queries -------------------------------------------------------------------------
    @property
    def bounds(self) -> tuple[float, float, float, float]:
        return (min(r.x0 for r in self.rooms), max(r.x1 for r in self.rooms),
                min(r.z0 for r in self.rooms), max(r.z1 for r in self.rooms))

    def room_at(self, x: float, z: float) -> int | None:
        """The room containing the point (on a shared wall line: the one it is deeper in)."""
        best, depth = None, -1e-6
        for r in self.rooms:
            d = r.inner_distance(x, z)
            if d >= depth:
                best, depth = r.index, d
        return best

    def room_name(self, index: int) -> str:
        return self.rooms[index].type

    def doors_of(self, room: int) -> list[Door]:
        return [d for d in self.doors if room in (d.a, d.b)]

    def wall_segments(self) -> np.ndarray:
        """All wall pieces that reach the floor, as (N, 2, 2) [[x, z], [x, z]] (shared walls once)."""
        if self._walls is None:
            lines: dict[tuple[str, float], list[tuple[float, float]]] = {}
            for r in self.rooms:
                for axis, line, lo, hi in _edges(r):
                    lines.setdefault((axis, round(line, 6)), []).append((lo, hi))
            segs = []
            for (axis, line), spans in sorted(lines.items()):
                holes = [(d.lo, d.hi) for d in self.doors if d.axis == axis and abs(d.line - line) < 1e-6]
                for lo, hi in _subtract(_union(spans), holes):
                    segs.append([[lo, line], [hi, line]] if axis == "x" else [[line, lo], [line, hi]])
            self._walls = np.asarray(segs, dtype=float).reshape(-1, 2, 2)
        return self._walls

    def portals(self, room: Room) -> list[tuple[str, float, float, float]]:
        """Doorways in this room's walls as (axis, line, lo, hi), for MiniWorld's add_portal."""
        out = []
        for axis, line, lo, hi in _edges(room):
            for d in self.doors:
                if d.axis == axis and abs(d.line - line) < 1e-6 and d.lo >= lo - 1e-6 and d.hi <= hi + 1e-6:
                    out.append((axis, line, d.lo, d.hi))
        return out

    def clearance(self, x: float, z: float) -> float:
        """Distance from the point to the nearest wall or landmark surface (its collision circle)."""
        d = float(_point_segment_distance(np.array([[x, z]]), self.wall_segments()).min())
        for l in self.landmarks:
            d = min(d, math.hypot(x - l.x, z - l.z) - l.radius)
        return d

    def blocked(self, x: float, z: float, radius: float = AGENT_RADIUS) -> bool:
        """MiniWorld's collision test (MiniWorldEnv.intersect): a wall or landmark within `radius`."""
        walls = self.wall_segments()
        if len(walls) and float(_point_segment_distance(np.array([[x, z]]), walls).min()) < radius:
            return True
        return any(math.hypot(x - l.x, z - l.z) < radius + l.radius for l in self.landmarks)

    def visible_rooms(self, x: float, z: float, heading: float, hfov_degrees: float, margin_degrees: float = 3.0,
                      max_depth: int = 6) -> list[tuple[int, float, float]]:
        """Rooms a camera at (x, z) looking along `heading` can see into, nearest first, each with
        the angular window (lo, hi) it shows through (radians from the heading, left positive).

        2D portal culling: walls are floor-to-ceiling, so another room shows only through a
        doorway, within the angle the doorway subtends (narrowed at every further doorway).
        """
        half = math.radians(hfov_degrees / 2 + margin_degrees)
        start = self.room_at(x, z)
        if start is None:
            return [(r.index, -half, half) for r in self.rooms]
        margin = math.radians(margin_degrees)
        windows = {start: [-half, half]}
        order = [start]
        queue = [(start, -half, half, None, 0)]
        while queue:
            room, lo, hi, came, depth = queue.pop(0)
            for door in self.doors_of(room):
                if door is came:
                    continue
                other = door.b if door.a == room else door.a
                if door.axis == "x":
                    ends, off, along = ((door.lo, door.line), (door.hi, door.line)), abs(z - door.line), x
                else:
                    ends, off, along = ((door.line, door.lo), (door.line, door.hi)), abs(x - door.line), z
                if off < 0.05 and door.lo <= along <= door.hi:
                    nlo, nhi = lo, hi  # standing in the doorway
                else:
                    a1, a2 = sorted(_wrap(math.atan2(-(ez - z), ex - x) - heading) for ex, ez in ends)
                    if a2 - a1 > math.pi:
                        continue  # the doorway is behind the camera
                    nlo, nhi = max(lo, a1 - margin), min(hi, a2 + margin)
                if nlo >= nhi:
                    continue
                if other in windows:
                    w = windows[other]
                    w[0], w[1] = min(w[0], nlo), max(w[1], nhi)
                else:
                    windows[other] = [nlo, nhi]
                    order.append(other)
                if depth + 1 < max_depth:
                    queue.append((other, nlo, nhi, door, depth + 1))
        return [(r, windows[r][0], windows[r][1]) for r in order]

    def landmark(self, name: str) -> Landmark | None:
        return next((l for l in self.landmarks if l.name == name), None)

    def free_mask(self, res: float = 0.05, radius: float = AGENT_RADIUS) -> tuple[np.ndarray, tuple[float, float]]:
        """Occupancy grid of agent centres that collide with nothing: (mask[z, x], (x_min, z_min)).

        Cell (i, j) has its centre at (x_min + (j + 0.5) res, z_min + (i + 0.5) res).
        """
        key = (res, radius)
        if key not in self._grids:  # the walls part is fixed; landmarks are added per call
            x0, x1, z0, z1 = self.bounds
            xs = x0 + (np.arange(int(math.ceil((x1 - x0) / res))) + 0.5) * res
            zs = z0 + (np.arange(int(math.ceil((z1 - z0) / res))) + 0.5) * res
            gx, gz = np.meshgrid(xs, zs)
            pts = np.stack([gx.ravel(), gz.ravel()], 1)
            free = np.zeros(len(pts), bool)
            for r in self.rooms:
                free |= (pts[:, 0] > r.x0) & (pts[:, 0] < r.x1) & (pts[:, 1] > r.z0) & (pts[:, 1] < r.z1)
            walls = self.wall_segments()
            idx = np.flatnonzero(free)
            for chunk in np.array_split(idx, max(1, len(idx) // 20000)):
                free[chunk] = _point_segment_distance(pts[chunk], walls).min(1) >= radius
            self._grids[key] = (free.reshape(gx.shape), gx, gz)
        free, gx, gz = self._grids[key]
        free = free.copy()
        for l in self.landmarks:
            free &= np.hypot(gx - l.x, gz - l.z) >= radius + l.radius
        return free, (self.bounds[0], self.bounds[2])

    def connected(self, res: float = 0.05) -> bool:
        """Every room's free floor is reachable from every other room's."""
        import cv2

        mask, (x0, z0) = self.free_mask(res)
        n, labels = cv2.connectedComponents(mask.astype(np.uint8), connectivity=8)
        seen = set()
        for r in self.rooms:
            i0, i1 = int((r.z0 - z0) / res) + 1, int((r.z1 - z0) / res) - 1
            j0, j1 = int((r.x0 - x0) / res) + 1, int((r.x1 - x0) / res) - 1
            ids = np.unique(labels[i0:i1, j0:j1][mask[i0:i1, j0:j1]])
            if len(ids) != 1:
                return False  # no free floor, or the room itself is cut in two
            seen.add(int(ids[0]))
        return len(seen) == 1


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def _edges(r: Room) -> list[tuple[str, float, float, float]]:
    return [("x", r.z0, r.x0, r.x1), ("x", r.z1, r.x0, r.x1), ("z", r.x0, r.z0, r.z1), ("z", r.x1, r.z0, r.z1)]


def _union(spans: list[tuple[float, float]]) -> list[tuple[float, float]]:
    out: list[list[float]] = []
    for lo, hi in sorted(spans):
        if out and lo <= out[-1][1] + 1e-9:
            out[-1][1] = max(out[-1][1], hi)
        else:
            out.append([lo, hi])
    return [(a, b) for a, b in out]


def _subtract(spans: list[tuple[float, float]], holes: list[tuple[float, float]]) -> list[tuple[float, float]]:
    out = []
    for lo, hi in spans:
        cur = lo
        for hlo, hhi in sorted(holes):
            if hhi <= cur or hlo >= hi:
                continue
            if hlo > cur + 1e-9:
                out.append((cur, hlo))
            cur = max(cur, hhi)
        if hi > cur + 1e-9:
            out.append((cur, hi))
    return out


def _point_segment_distance(p: np.ndarray, segs: np.ndarray) -> np.ndarray:
    """(P, 2) points x (S, 2, 2) segments -> (P, S) distances."""
    a, b = segs[None, :, 0], segs[None, :, 1]
    ab = b - a
    t = np.clip(np.sum((p[:, None] - a) * ab, -1) / np.maximum(np.sum(ab * ab, -1), 1e-12), 0.0, 1.0)
    c = a + t[..., None] * ab
    return np.linalg.norm(p[:, None] - c, axis=-1)


# ---------------------------------------------------------------------------------------
# generation

@dataclass(frozen=True)
class LayoutParams:
    columns: int  # room slots per row along the hallway
    end_room_prob: float  # chance of an extra room at the hallway's east end
    merge_prob: float  # chance, per row, that two neighbouring slots form one big room
    side_door_prob: float  # chance that neighbouring rooms also share a doorway


LAYOUTS = {
    "r2r": LayoutParams(columns=3, end_room_prob=0.4, merge_prob=0.3, side_door_prob=0.35),
    "rxr": LayoutParams(columns=4, end_room_prob=0.6, merge_prob=0.3, side_door_prob=0.35),
}

_DOOR_CLEAR = 1.3  # keep landmarks this far (plus their radius) from a doorway's centre


def generate_house(house_id: str, kind: str, seed: int) -> House:
    """A deterministic house for (kind, seed)."""
    rng = np.random.default_rng(seed)
    lp = LAYOUTS[kind]
    q = lambda lo, hi: round(float(rng.uniform(lo, hi)), 2)  # noqa: E731 - short-lived helper
    widths = [q(4.2, 5.6) for _ in range(lp.columns)]
    north, hall, south = q(4.2, 5.4), q(2.0, 2.4), q(4.2, 5.4)
    xs = np.concatenate([[0.0], np.cumsum(widths)]).round(2)
    length = float(xs[-1])

    # Slots per row as [first column, last column]; maybe merge one neighbouring pair.
    rows = {}
    for row in ("north", "south"):
        slots = [[i, i] for i in range(lp.columns)]
        if rng.random() < lp.merge_prob:
            i = int(rng.integers(0, lp.columns - 1))
            slots[i:i + 2] = [[i, i + 1]]
        rows[row] = slots
    end_room = rng.random() < lp.end_room_prob
    n_rooms = len(rows["north"]) + len(rows["south"]) + int(end_room)
    while n_rooms > len(ROOM_TYPES):  # every room type at most once per house
        row = "north" if len(rows["north"]) >= len(rows["south"]) else "south"
        i = int(rng.integers(0, len(rows[row]) - 1))
        rows[row][i:i + 2] = [[rows[row][i][0], rows[row][i + 1][1]]]
        n_rooms -= 1
    types = list(rng.permutation(ROOM_TYPES))

    rooms = [Room(0, "hallway", 0.0, length, north, north + hall)]
    doors: list[Door] = []
    z_bands = {"north": (0.0, north), "south": (north + hall, north + hall + south)}
    by_row: dict[str, list[Room]] = {}
    for row in ("north", "south"):
        z0, z1 = z_bands[row]
        by_row[row] = []
        for c0, c1 in rows[row]:
            r = Room(len(rooms), str(types.pop()), float(xs[c0]), float(xs[c1 + 1]), z0, z1)
            rooms.append(r)
            by_row[row].append(r)
            line = north if row == "north" else north + hall
            doors.append(_door(rng, r.index, 0, "x", line, r.x0, r.x1))
        for left, right in zip(by_row[row], by_row[row][1:]):
            if rng.random() < lp.side_door_prob:
                doors.append(_door(rng, left.index, right.index, "z", left.x1, z0, z1))
    if end_room:
        width = q(4.2, 5.2)
        total = north + hall + south
        r = Room(len(rooms), str(types.pop()), length, round(length + width, 2), 0.0, total)
        rooms.append(r)
        doors.append(_door(rng, 0, r.index, "z", length, north, north + hall, margin=0.45))
        for row in ("north", "south"):
            if rng.random() < lp.side_door_prob:
                z0, z1 = z_bands[row]
                doors.append(_door(rng, by_row[row][-1].index, r.index, "z", length, z0, z1))

    house = House(house_id, kind, int(seed), rooms, doors)
    _place_landmarks(house, rng)
    return house


def _door(rng, a: int, b: int, axis: str, line: float, lo: float, hi: float, margin: float = 0.7) -> Door:
    width = round(float(rng.uniform(1.15, 1.4)), 2)
    lo_c, hi_c = lo + margin + width / 2, hi - margin - width / 2
    centre = (lo + hi) / 2 if hi_c <= lo_c else float(rng.uniform(lo_c, hi_c))
    return Door(a, b, axis, round(line, 2), round(centre - width / 2, 3), round(centre + width / 2, 3))


def _place_landmarks(house: House, rng: np.random.Generator) -> None:
    """At most one landmark per colour class in the house, near the walls, clear of doorways.

    A landmark that would cut the free space in two is dropped. The hallway only takes narrow
    landmarks, pushed against a wall, so it stays easy to walk along.
    """
    by_colour: dict[str, list[str]] = {}
    for name, style in LANDMARKS.items():
        by_colour.setdefault(style.colour, []).append(name)
    colours = list(rng.permutation(sorted(by_colour)))
    order = list(rng.permutation(len(house.rooms)))
    # Every room gets one landmark first (if colours last), then a second pass for big rooms.
    passes = order + [i for i in order if _area(house.rooms[i]) > 22 and house.rooms[i].type != "hallway"]
    for idx in passes:
        if not colours:
            break
        room = house.rooms[idx]
        # A landmark of the room's own wall colour would vanish against the walls.
        fits = [c for c in colours if c != ROOM_STYLES[room.type].wall_colour]
        if not fits:
            continue
        colour = fits[0]
        names = sorted(by_colour[colour])
        if room.type == "hallway":
            names = [n for n in names if LANDMARKS[n].radius <= 0.45]
        if not names:
            continue
        name = str(rng.choice(names))
        spot = _spot(house, room, LANDMARKS[name].radius, rng)
        if spot is None:
            continue
        house.landmarks.append(Landmark(name, room.index, spot[0], spot[1], round(float(rng.uniform(-math.pi, math.pi)), 3)))
        if not house.connected():
            house.landmarks.pop()
            continue
        colours.remove(colour)


def _area(r: Room) -> float:
    return (r.x1 - r.x0) * (r.z1 - r.z0)


def _spot(house: House, room: Room, radius: float, rng: np.random.Generator) -> tuple[float, float] | None:
    """A point in `room` within ~1 m of a wall, clear of doorways and other landmarks."""
    margin = radius + (0.05 if room.type == "hallway" else 0.15)
    for _ in range(200):
        x = float(rng.uniform(room.x0 + margin, room.x1 - margin))
        z = float(rng.uniform(room.z0 + margin, room.z1 - margin))
        if room.type != "hallway" and room.inner_distance(x, z) > margin + 0.9:
            continue  # keep the middle of rooms free, like furniture along the walls
        if any(math.dist((x, z), d.centre) < _DOOR_CLEAR + radius for d in house.doors):
            continue
        if any(math.hypot(x - l.x, z - l.z) < radius + l.radius + 1.0 for l in house.landmarks):
            continue
        return round(x, 3), round(z, 3)
    return None
