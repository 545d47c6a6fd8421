"""Frames: each observation is JPEG-encoded once and reused by every call that attaches it.

Which archived frames go with a call is decided by an explicit `ImagePolicy`, so a frame
mentioned in the text is never assumed to be visible: the context renderer marks each
mentioned frame as attached or not.
"""

from __future__ import annotations

import base64
from dataclasses import dataclass

import cv2
import numpy as np

from navharness.types import Observation


@dataclass
class ImagePolicy:
    current: bool = True  # the latest observation
    keyframes: bool = True  # memory keyframes (one per verified completion)
    recent_frames: int = 2  # last k frames of the recent history r, before the current one
    max_images: int = 8  # hard cap per call; the current view is never dropped


@dataclass
class Frame:
    index: int
    jpeg: bytes
    width: int
    height: int

    @property
    def data_url(self) -> str:
        return "data:image/jpeg;base64," + base64.b64encode(self.jpeg).decode("ascii")


def encode_jpeg(rgb: np.ndarray, quality: int) -> bytes:
    ok, buf = cv2.imencode(".jpg", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, quality])
    if not ok:
        raise ValueError("could not encode observation as JPEG")
    return buf.tobytes()


class FrameArchive:
    """All frames of one episode, by index; encoding happens once, in `add`."""

    def __init__(self, jpeg_quality: int = 85):
        self.jpeg_quality = jpeg_quality
        self.frames: list[Frame] = []
        self._urls: dict[int, str] = {}

    def add(self, obs: Observation) -> int:
        """Archive an observation; uses its JPEG if the env thread already encoded it."""
        jpeg = obs.jpeg if obs.jpeg is not None else encode_jpeg(obs.rgb, self.jpeg_quality)
        frame = Frame(len(self.frames), jpeg, obs.rgb.shape[1], obs.rgb.shape[0])
        self.frames.append(frame)
        return frame.index

    def data_url(self, index: int) -> str:
        if index not in self._urls:
            self._urls[index] = self.frames[index].data_url
        return self._urls[index]

    def __len__(self) -> int:
        return len(self.frames)


def select_frames(policy: ImagePolicy, current: int | None, keyframes: list[int], recent: list[int]) -> list[int]:
    """Frames to attach, oldest first, without repeats; capped at policy.max_images.

    Priority when capping: current view, then recent frames, then keyframes (newest first).
    """
    chosen: list[int] = []
    if policy.current and current is not None:
        chosen.append(current)
    if policy.recent_frames > 0:
        chosen += [f for f in reversed(recent[-policy.recent_frames - 1 :]) if f != current][: policy.recent_frames]
    if policy.keyframes:
        chosen += list(reversed(keyframes))
    unique = list(dict.fromkeys(chosen))[: max(policy.max_images, 1 if current is not None else 0)]
    return sorted(unique)
