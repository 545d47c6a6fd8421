"""backbone=heuristic: the instruction grammar, colour vision, replies every role can read,
determinism, and that it answers from the request alone."""

from __future__ import annotations

import base64
import json
import re
from pathlib import Path

import cv2
import numpy as np
import pytest

from navharness import registry
from navharness.harness import AsyncEpisodeEnv, EpisodeContext
from navharness.parsing import parse_actions, parse_json_object
from navharness.plugins.backbones.heuristic import HeuristicBackbone, HeuristicConfig
from navharness.plugins.backbones.heuristic.appearance import LANDMARK_LOOKS, ROOM_COLOURS
from navharness.plugins.backbones.heuristic.doorways import openings
from navharness.plugins.backbones.heuristic.instructions import match_clause, parse
from navharness.plugins.backbones.heuristic.vision import COLOURS, View, decode
from navharness.plugins.harnesses.navharness import NavHarness, NavHarnessConfig
from navharness.plugins.harnesses.single_agent import SingleAgent, SingleAgentConfig
from navharness.recorder import EpisodeRecorder

from fakes import LineEnv, LineEnvConfig, LineEpisode

EMBEDDED = Path(__file__).parents[1] / "navharness" / "plugins" / "envs" / "embedded"
GRAMMAR = EMBEDDED / "INSTRUCTIONS.md"

# Template key (INSTRUCTIONS.md) -> the clause kinds the parser may read it as. An
# orientation shares its words with a plain turn; the position in the instruction decides.
KINDS = {
    "orient_around": {"orient_around"}, "orient": {"turn"}, "orient_slight": {"turn_slight"},
    "straight": {"straight"}, "exit_into": {"exit_into"}, "exit_turn": {"exit_turn"}, "exit": {"exit"},
    "enter": {"enter"}, "enter_turn": {"enter_turn"}, "turn": {"turn"}, "turn_slight": {"turn_slight"},
    "turn_sharp": {"turn_sharp"}, "turn_at": {"turn_at"}, "pass": {"pass"}, "pass_side": {"pass"},
    "along_hallway": {"along"}, "across": {"across"}, "stop_landmark": {"stop_landmark"},
    "stop_centre": {"stop_centre"}, "start": {"start"}, "describe": {"describe"}, "walk": {"walk"},
}
FILL = {"room": "laundry room", "room2": "hallway", "landmark": "first aid kit", "dir": "left", "side": "right",
        "n": "twenty-one", "walls": "pink", "floor": "a black and white checkered floor"}


def grammar_templates() -> list[tuple[str, str]]:
    if not GRAMMAR.exists():
        pytest.skip("the embedded benchmark's INSTRUCTIONS.md is not there")
    out = []
    for line in GRAMMAR.read_text().splitlines():
        m = re.match(r"- `(\w+)`: (.*)$", line)
        if m and m.group(1) in KINDS:
            out += [(m.group(1), t) for t in re.findall(r"`([^`]+)`", m.group(2))]
    return out


def test_every_documented_template_is_read_with_its_slots():
    templates = grammar_templates()
    assert len(templates) > 60
    for key, template in templates:
        text = template.format(**FILL)
        first = re.split(r"(?<=[.;])\s|\. ", text)[0]  # a stop sentence may have a tail
        found = match_clause(first)
        assert found is not None, template
        kind, slots = found
        assert kind in KINDS[key], (template, kind)
        for slot in re.findall(r"\{(\w+)\}", template):
            if slot in slots:
                assert slots[slot] == FILL[slot], (template, slot, slots)


def test_documented_example_becomes_steps():
    route = parse("Turn around and go straight. Exit the kitchen into the hallway. Go along the hallway "
                  "and turn right into the laundry room. Wait next to the desk.")
    assert [(s.kind, s.room, s.side, s.landmark) for s in route.steps] == [
        ("orient", "", "", ""), ("room", "hallway", "", ""), ("room", "laundry room", "right", ""),
        ("stop_landmark", "laundry room", "", "desk")]
    assert route.steps[0].angle == 180 and route.steps[2].came_from == "hallway"
    assert route.steps[2].hints == ("Go along the hallway",)


def test_rxr_sentences_give_rooms_colours_and_distances():
    route = parse("You start in the office, which has purple walls and a grey tiled floor. First, turn slightly right. "
                  "Move ahead roughly two meters. Walk out of the office through the doorway. Enter the hallway. "
                  "The hallway has white walls and a grey concrete floor. Walk forward about thirteen meters. "
                  "Turn left into the kitchen. This room has yellow walls and a black and white checkered floor. "
                  "Walk up to the first aid kit and stop next to it.")
    assert route.start_room == "office" and route.colours["kitchen"] == "yellow"
    kinds = [(s.kind, s.room, s.metres) for s in route.steps]
    assert kinds == [("orient", "office", 0.0), ("room", "hallway", 2.0), ("room", "kitchen", 13.0),
                     ("stop_landmark", "kitchen", 0.0)]
    assert route.steps[0].angle == -45 and route.steps[2].side == "left"


def test_an_exit_with_a_turn_into_the_hallway_turns_there():
    route = parse("Walk out of the bathroom and turn left into the hallway, then continue down the hallway. "
                  "Go into the laundry room and wait next to the desk.")
    assert [(s.kind, s.room, s.angle) for s in route.steps][:3] == [("room", "hallway", 0), ("turn", "hallway", 90),
                                                                  ("room", "laundry room", 0)]


def test_vocabulary_matches_the_environment():
    from navharness.plugins.envs.embedded.house import LANDMARKS, ROOM_STYLES

    assert ROOM_COLOURS == {name: style.wall_colour for name, style in ROOM_STYLES.items()}
    assert set(LANDMARK_LOOKS) == set(LANDMARKS)
    for name, look in LANDMARK_LOOKS.items():
        assert (look.colour, look.height) == (LANDMARKS[name].colour, LANDMARKS[name].height), name


# -- vision ---------------------------------------------------------------------------------

def hsv_colour(h: int, s: int, v: int) -> tuple[int, int, int]:
    bgr = cv2.cvtColor(np.uint8([[[h, s, v]]]), cv2.COLOR_HSV2BGR)[0, 0]
    return tuple(int(c) for c in bgr)


def synthetic_room(width=640, height=480) -> np.ndarray:
    """Pink walls meeting a pale floor 3.3 m ahead, a doorway showing white walls on the
    right, and a red box standing on the floor left of centre (camera 1.25 m, hfov 90)."""
    img = np.zeros((height, width, 3), np.uint8)
    img[:] = hsv_colour(158, 130, 230)  # laundry room pink
    foot = 300  # wall foot row: 1.25 * 320 / (300 - 240) = 6.7 m
    img[foot:] = (200, 200, 200)  # white tiled floor
    img[120:foot - 20, 420:500] = (215, 215, 212)  # hallway wall through a doorway, 10 m away,
    img[foot - 20:foot, 420:500] = (140, 140, 140)  # above the hallway's grey floor
    img[270:340, 180:250] = hsv_colour(0, 255, 230)  # red box: foot at row 340 -> 4 m, 18 deg left
    return img


def data_url(bgr: np.ndarray) -> str:
    ok, buf = cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, 90])
    return "data:image/jpeg;base64," + base64.b64encode(buf.tobytes()).decode()


def test_colours_doorways_and_landmarks_on_a_synthetic_view():
    view = View(decode(data_url(synthetic_room())))
    pink, white = COLOURS.index("pink"), COLOURS.index("white")
    assert view.w == 320 and view.dominant() == pink
    assert 0.1 < view.fraction(white) < 0.15  # the doorway: 80 of 640 columns
    door = openings(view, white, here=pink)[0]
    assert door.bearing == pytest.approx(23.5, abs=2)
    assert door.centre is not None and 6.0 < door.centre[1] < 7.5  # in the pink wall, 6.7 m ahead
    box = view.find("red box")
    assert box is not None and box.bearing == pytest.approx(-18.2, abs=1.5)
    assert box.distance == pytest.approx(4.0, rel=0.1)
    assert view.find("blue ball") is None
    assert 2.5 < view.free_towards(0.0) < 7.0  # the box is off to the left; the wall is ahead


# -- requests and replies -------------------------------------------------------------------

def goal_request(image_url: str) -> list[dict]:
    """A Goal Agent request written by hand, in the prompts' format."""
    system = ("You operate a ground robot.\n\nNavigation instruction:\nTurn left. Exit the laundry room into the hallway. "
              "Stop next to the red box.\n\nThe robot has four primitive actions: FORWARD moves 0.25 m, LEFT/RIGHT "
              "turns in place by 15 degrees.\n\nYour role: the Goal Agent. Decide the next local goal.")
    user = [{"type": "text", "text": "## Memory\n(empty)\n## Recent history since the last memory update\n(none)\n"
                                     "## Current view\nframe 0 (attached):"},
            {"type": "image_url", "image_url": {"url": image_url}}]
    return [{"role": "system", "content": system}, {"role": "user", "content": user}]


async def test_a_hand_built_request_gets_a_usable_and_deterministic_reply():
    backbone = HeuristicBackbone()
    messages = goal_request(data_url(synthetic_room()))
    first = await backbone.complete(messages)
    again = await HeuristicBackbone().complete(json.loads(json.dumps(messages)))
    assert first.text == again.text  # same request, same reply, whichever instance
    reply = parse_json_object(first.text)
    assert reply["goal"].startswith("Step 1 of 3") and reply["is_final"] is False
    assert first.usage.complete and first.usage.input_tokens >= 425 and first.usage.output_tokens > 0
    assert backbone.model == "heuristic" and backbone.supports_tools is False


async def test_visuomotor_reply_on_a_hand_built_request_moves():
    system = ("Navigation instruction:\nStop next to the red box.\n\nThe robot has four primitive actions.\n\n"
              "Your role: the Visuomotor Agent. Choose the next movements toward the active goal.\n"
              "- Send at most 20 primitives per reply.")
    user = [{"type": "text", "text": "## Memory\n(empty)\n## Recent history since the last memory update\n(none)\n"
                                     "## Active goal 0 (final goal: its completion is the instructed stopping condition)\n"
                                     "goal: Step 1 of 1: stop next to the red box.\nverification question: near?\n"
                                     "## Current view\nframe 0 (attached):"},
            {"type": "image_url", "image_url": {"url": data_url(synthetic_room())}}]
    reply = parse_json_object((await HeuristicBackbone().complete([{"role": "system", "content": system},
                                                                   {"role": "user", "content": user}])).text)
    batch = parse_actions(reply["actions"], 20)
    assert batch.actions and batch.actions[0].value == "LEFT"  # the box is left of centre
    assert "red box" in reply["reasoning"]


def line_context(backbone, memory="goal", verifier="llm"):
    cfg = LineEnvConfig()
    episode = LineEnv(cfg).episodes()[0]
    env = LineEpisode(episode, cfg)
    recorder = EpisodeRecorder("0", "attempt")
    ctx = EpisodeContext(episode, AsyncEpisodeEnv(env, None), backbone, recorder, 8, 0,
                         memory=registry.build("memory", {"name": memory}),
                         verifier=registry.build("verifier", {"name": verifier}))
    return ctx, recorder


@pytest.mark.parametrize("memory,verifier", [("goal", "llm"), ("none", "self"), ("truncate", "none"), ("goal", "vote")])
async def test_every_role_reply_parses_in_a_navharness_episode(memory, verifier):
    ctx, recorder = line_context(HeuristicBackbone(), memory, verifier)
    await NavHarness(NavHarnessConfig()).run(ctx)
    roles = {c["role"] for c in recorder.calls}
    assert "goal" in roles and "visuomotor" in roles
    assert all(c["error"] is None for c in recorder.calls), [c["error"] for c in recorder.calls if c["error"]]


async def test_single_agent_json_mode_and_compaction_parse():
    ctx, recorder = line_context(HeuristicBackbone(), memory="truncate")
    ctx.memory = registry.build("memory", {"name": "truncate", "keep_last": 2, "compact": True})
    await SingleAgent(SingleAgentConfig()).run(ctx)
    roles = [c["role"] for c in recorder.calls]
    assert "agent" in roles and "compaction" in roles
    assert all(c["error"] is None for c in recorder.calls)


async def test_conf_names_every_config_field():
    from dataclasses import fields

    from omegaconf import OmegaConf

    node = OmegaConf.load(Path(__file__).parents[1] / "conf" / "backbone" / "heuristic.yaml")
    assert node.name == "heuristic"
    assert set(node) == {f.name for f in fields(HeuristicConfig)}
    assert isinstance(registry.build("backbone", node), HeuristicBackbone)
