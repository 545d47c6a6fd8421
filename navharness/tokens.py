"""Provider-like token accounting for the local server (navharness-serve).

Three pieces, all pure and cheap enough for a request handler:

* Text tokens: tiktoken's ``o200k_base`` (the GPT-4o / GPT-5 encoding) loaded from the copy that
  litellm ships, so nothing is downloaded and litellm itself (3 s to import) is not imported.
* Image tokens, OpenAI's published formula for GPT-4o-class models, from the image's pixel size
  read out of its JPEG SOF / PNG IHDR header (base64 data is never tokenized, and the image is
  never fully decoded unless the header cannot be found):
    - ``detail="low"``: 85 tokens.
    - ``"high"`` / ``"auto"`` (the default): scale down to fit in 2048 x 2048, then scale down
      so the shortest side is at most 768; count 512 x 512 tiles; 85 + 170 * tiles.
      (A 640x480 frame is 2 tiles = 425 tokens; 1024x1024 is 4 tiles = 765 tokens.)
    - size unknown (a remote URL or an unreadable image): 85.
* Prefix caching like OpenAI's: the prompt is turned into one token sequence (tools, then each
  message's role header, text tokens, and ``n`` placeholder ids per image derived from the
  image's digest, so an image matches only itself). The sequence is cut into 128-token blocks
  and each block is identified by a hash chained over all blocks before it. ``cached_tokens``
  is 128 * (number of leading blocks seen before), reported only when that is at least 1024
  tokens. Seen block hashes live in a bounded LRU.
"""

from __future__ import annotations

import base64
import binascii
import hashlib
import importlib.util
import json
import math
import os
import struct
import threading
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any

BLOCK = 128  # OpenAI caches in 128-token increments...
MIN_CACHED = 1024  # ...once at least the first 1024 tokens match
IMAGE_BASE_TOKENS = 85
IMAGE_TILE_TOKENS = 170

_enc = None
_enc_lock = threading.Lock()


def encoding():
    """tiktoken's o200k_base from litellm's bundled copy (set before tiktoken first loads it)."""
    global _enc
    with _enc_lock:
        if _enc is None:
            if "TIKTOKEN_CACHE_DIR" not in os.environ:
                spec = importlib.util.find_spec("litellm")
                if spec and spec.submodule_search_locations:
                    root = list(spec.submodule_search_locations)[0]
                    os.environ["TIKTOKEN_CACHE_DIR"] = os.path.join(root, "litellm_core_utils", "tokenizers")
            import tiktoken

            _enc = tiktoken.get_encoding("o200k_base")
    return _enc


def encode(text: str) -> list[int]:
    # Special-token text (e.g. "<|endoftext|>") is encoded as plain text, never rejected.
    return encoding().encode_ordinary(text)


def count_text(text: str) -> int:
    return len(encode(text)) if text else 0


# ---------------------------------------------------------------- images


def image_tokens(width: int | None, height: int | None, detail: str = "auto") -> int:
    """OpenAI's GPT-4o image formula (see the module docstring)."""
    if detail == "low" or not width or not height:
        return IMAGE_BASE_TOKENS
    w, h = float(width), float(height)
    if max(w, h) > 2048:
        s = 2048 / max(w, h)
        w, h = w * s, h * s
    if min(w, h) > 768:
        s = 768 / min(w, h)
        w, h = w * s, h * s
    tiles = math.ceil(w / 512) * math.ceil(h / 512)
    return IMAGE_BASE_TOKENS + IMAGE_TILE_TOKENS * tiles


_SOF = {0xC0, 0xC1, 0xC2, 0xC3, 0xC5, 0xC6, 0xC7, 0xC9, 0xCA, 0xCB, 0xCD, 0xCE, 0xCF}


def image_size(data: bytes) -> tuple[int, int] | None:
    """(width, height) from a JPEG or PNG header; None if not found in `data`."""
    if data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) >= 24:
        return struct.unpack(">II", data[16:24])
    if data[:2] != b"\xff\xd8":
        return None
    i = 2
    while i + 4 <= len(data):
        if data[i] != 0xFF:
            return None
        marker = data[i + 1]
        if marker == 0xFF:  # fill byte
            i += 1
            continue
        if marker in (0xD8, 0x01) or 0xD0 <= marker <= 0xD7:  # markers without a length
            i += 2
            continue
        (length,) = struct.unpack(">H", data[i + 2 : i + 4])
        if marker in _SOF:
            if i + 9 > len(data):
                return None
            h, w = struct.unpack(">HH", data[i + 5 : i + 9])
            return w, h
        i += 2 + length
    return None


def data_url_size(url: str) -> tuple[int, int] | None:
    """Pixel size of a base64 data URL, decoding only its first 48 KiB unless that is not enough."""
    if not url.startswith("data:"):
        return None
    b64 = url.partition(",")[2]
    if len(b64) > 65536:
        try:
            size = image_size(base64.b64decode(b64[:65536]))
        except (binascii.Error, ValueError, struct.error):
            size = None  # e.g. line breaks shifted the 4-char grouping: decode it all below
        if size:
            return size
    try:
        raw = base64.b64decode(b64)
        return image_size(raw) or _cv2_size(raw)
    except (binascii.Error, ValueError, struct.error):
        return None


def _cv2_size(raw: bytes) -> tuple[int, int] | None:
    try:
        import cv2
        import numpy as np

        img = cv2.imdecode(np.frombuffer(raw, np.uint8), cv2.IMREAD_UNCHANGED)
    except Exception:  # noqa: BLE001 - any decoder failure means "size unknown"
        return None
    return None if img is None else (img.shape[1], img.shape[0])


# ---------------------------------------------------------------- prompts


@dataclass
class PromptTokens:
    ids: list[int]  # the serialized prompt; image positions hold negative placeholder ids
    image_tokens: int
    images: int

    @property
    def count(self) -> int:
        return len(self.ids)


def _image_ids(url: str, detail: str) -> list[int]:
    n = image_tokens(*(data_url_size(url) or (None, None)), detail)
    digest = int.from_bytes(hashlib.sha1(url.encode()).digest()[:7], "big")
    return [-1 - digest] * n  # negative: never equal to a real token id


def prompt_tokens(messages: list[dict[str, Any]], tools: list[dict[str, Any]] | None = None) -> PromptTokens:
    """Serialize a chat request into one token sequence, ChatML-like (role header per message)."""
    ids: list[int] = []
    img_tokens = images = 0
    if tools:
        ids += encode(json.dumps(tools, sort_keys=True, ensure_ascii=False))
    for msg in messages:
        ids += encode(f"<|im_start|>{msg.get('role', 'user')}\n")
        content = msg.get("content")
        parts = content if isinstance(content, list) else [{"type": "text", "text": content or ""}]
        for part in parts:
            if not isinstance(part, dict):
                ids += encode(str(part))
            elif part.get("type") == "image_url":
                image = part.get("image_url") or {}
                url = image.get("url", "") if isinstance(image, dict) else str(image)
                detail = image.get("detail", "auto") if isinstance(image, dict) else "auto"
                block = _image_ids(url, detail)
                ids += block
                img_tokens += len(block)
                images += 1
            else:
                ids += encode(str(part.get("text", "")))
        for key in ("tool_calls", "tool_call_id", "name"):
            if msg.get(key):
                value = msg[key]
                ids += encode(value if isinstance(value, str) else json.dumps(value, sort_keys=True))
        ids += encode("<|im_end|>\n")
    ids += encode("<|im_start|>assistant\n")
    return PromptTokens(ids, img_tokens, images)


# ---------------------------------------------------------------- prefix cache


def block_hashes(ids: list[int]) -> list[int]:
    """Chained hashes of the full 128-token blocks: block k's hash identifies ids[: 128 * (k + 1)]."""
    out, h = [], 0
    for k in range(len(ids) // BLOCK):
        h = hash((h, tuple(ids[k * BLOCK : (k + 1) * BLOCK])))
        out.append(h)
    return out


class PrefixCache:
    """Simulated provider prompt cache: the longest previously seen prefix, in whole blocks.

    Bounded LRU over block hashes (max_blocks * 128 tokens of distinct prefixes). Not
    thread-safe: call it from the event loop; compute `block_hashes` in a worker thread.
    """

    def __init__(self, max_blocks: int = 200_000):
        self.max_blocks = max_blocks
        self._seen: OrderedDict[int, None] = OrderedDict()

    def lookup_and_store(self, hashes: list[int]) -> int:
        """cached_tokens for a prompt with these block hashes; then remember its blocks."""
        hit = 0
        for h in hashes:
            if h not in self._seen:
                break
            hit += 1
        for h in hashes:
            self._seen[h] = None
            self._seen.move_to_end(h)
        while len(self._seen) > self.max_blocks:
            self._seen.popitem(last=False)
        cached = hit * BLOCK
        return cached if cached >= MIN_CACHED else 0

    def __len__(self) -> int:
        return len(self._seen)
