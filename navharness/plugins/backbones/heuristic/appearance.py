"""What the heuristic knows about the world it looks at: its visual vocabulary.

A VLM brings its own knowledge of what a kitchen or a traffic cone looks like; the heuristic
brings this table instead. It is written from the embedded benchmark's documentation (its
INSTRUCTIONS.md): room names -> wall colour words, landmark names -> colour signature and
height. A test checks it against the environment's own tables, so the two cannot drift.

HSV values are OpenCV's (H 0-179, S and V 0-255).
"""

from __future__ import annotations

from dataclasses import dataclass

# Room name -> the colour word of its walls.
ROOM_COLOURS: dict[str, str] = {
    "hallway": "white",
    "kitchen": "yellow",
    "living room": "green",
    "bedroom": "blue",
    "bathroom": "turquoise",
    "office": "purple",
    "dining room": "red",
    "laundry room": "pink",
    "storage room": "brown",
}
COLOUR_ROOMS = {colour: room for room, colour in ROOM_COLOURS.items()}

# Wall colour word -> hue interval [lo, hi) of the wall (white: unsaturated). Walls are flat
# tinted surfaces: the hue is stable under the scene's white lighting, brightness is not.
WALL_HUES: dict[str, tuple[int, int]] = {
    "red": (-9, 8),  # wraps around 180
    "brown": (8, 22),
    "yellow": (22, 40),
    "green": (40, 75),
    "turquoise": (75, 100),
    "blue": (100, 124),
    "purple": (124, 145),
    "pink": (145, 171),
}
WHITE_MAX_S = 45  # walls less saturated than this are white (the hallway)


def hue_between(h, lo: int, hi: int):
    """h in [lo, hi) on the hue circle (a negative lo wraps around 180); arrays or numbers."""
    return ((h >= lo) & (h < hi)) if lo >= 0 else ((h >= 180 + lo) | (h < hi))


@dataclass(frozen=True)
class Signature:
    """Pixels of a landmark: a hue interval with saturation and brightness ranges."""

    hue: tuple[int, int]  # [lo, hi); a negative lo wraps around 180
    s: tuple[int, int]  # inclusive
    v: tuple[int, int]
    whole: bool = True  # the signature covers the whole object (its height can be checked)

    def matches(self, h, s, v):
        """Per pixel (arrays) or for one colour (numbers)."""
        return hue_between(h, *self.hue) & (s >= self.s[0]) & (s <= self.s[1]) & (v >= self.v[0]) & (v <= self.v[1])


@dataclass(frozen=True)
class LandmarkLook:
    colour: str  # colour class, unique per house
    height: float  # metres, for distance from the top edge
    radius: float  # metres, its footprint
    signature: Signature


LANDMARK_LOOKS: dict[str, LandmarkLook] = {
    "red ball": LandmarkLook("red", 0.6, 0.43, Signature((-8, 7), (190, 255), (90, 255))),
    "red box": LandmarkLook("red", 0.7, 0.49, Signature((-8, 7), (215, 255), (90, 255))),
    "first aid kit": LandmarkLook("red", 0.5, 0.32, Signature((-8, 7), (150, 255), (60, 215))),
    # Only the cone's orange bands match (white stripes between them): no height check.
    "traffic cone": LandmarkLook("orange", 0.8, 0.36, Signature((9, 21), (190, 255), (160, 255), whole=False)),
    "rubber duck": LandmarkLook("yellow", 0.6, 0.4, Signature((20, 34), (215, 255), (120, 255))),
    "yellow ball": LandmarkLook("yellow", 0.6, 0.43, Signature((20, 34), (200, 255), (120, 255))),
    "yellow box": LandmarkLook("yellow", 0.7, 0.49, Signature((24, 35), (225, 255), (120, 255))),
    "green ball": LandmarkLook("green", 0.6, 0.43, Signature((48, 72), (215, 255), (90, 255))),
    "green box": LandmarkLook("green", 0.7, 0.49, Signature((50, 70), (225, 255), (90, 255))),
    "pine tree": LandmarkLook("green", 1.4, 0.56, Signature((38, 80), (175, 255), (20, 215))),
    "blue ball": LandmarkLook("blue", 0.6, 0.43, Signature((113, 127), (200, 255), (60, 255))),
    "blue box": LandmarkLook("blue", 0.7, 0.49, Signature((114, 126), (225, 255), (60, 255))),
    "barrel": LandmarkLook("blue", 1.0, 0.49, Signature((96, 112), (75, 150), (50, 175))),
    "purple ball": LandmarkLook("purple", 0.6, 0.43, Signature((130, 156), (165, 255), (110, 255))),
    "purple box": LandmarkLook("purple", 0.7, 0.49, Signature((129, 139), (185, 255), (110, 255))),
    # The chair's upholstery is a dark, greyish maroon; the desk a dark, saturated brown
    # (wooden floors are paler or less saturated).
    "swivel chair": LandmarkLook("black", 1.0, 0.42, Signature((-12, 9), (35, 125), (20, 125))),
    "desk": LandmarkLook("brown", 0.8, 0.47, Signature((5, 21), (125, 215), (20, 112))),
}
LANDMARK_NAMES = sorted(LANDMARK_LOOKS, key=len, reverse=True)  # longest first, for parsing
ROOM_NAMES = sorted(ROOM_COLOURS, key=len, reverse=True)
