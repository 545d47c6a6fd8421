"""Pure-geometry motion and the shortest-path follower (no GL).

`step_pose` repeats MiniWorld's float arithmetic (move_agent, turn_agent) exactly, so a rollout
here (ground truth, oracle look-ahead) lands on the same positions as the rendered episode.
"""

from __future__ import annotations

import math

import numpy as np

from navharness.plugins.envs.embedded.geodesic import GoalField
from navharness.plugins.envs.embedded.house import House
from navharness.types import Action

# habitat's action ids, used in the VLN-CE ground-truth files
ACTION_IDS = {Action.STOP: 0, Action.FORWARD: 1, Action.LEFT: 2, Action.RIGHT: 3}

STOP_DISTANCE = 0.5  # the oracle stops this close (geodesic) to the goal
_TURN_COST = 0.001  # metres per turn step: breaks ties towards fewer turns, never outweighs progress


def step_pose(house: House, x: float, z: float, heading: float, action: Action, forward: float,
              turn_degrees: float) -> tuple[float, float, float, bool]:
    """(x, z, heading) after one primitive, and whether a FORWARD was blocked."""
    if action == Action.FORWARD:
        nx, nz = x + math.cos(heading) * forward, z + -math.sin(heading) * forward
        if house.blocked(nx, nz):
            return x, z, heading, True
        return nx, nz, heading, False
    if action == Action.LEFT:
        return x, z, heading + turn_degrees * (math.pi / 180), False
    if action == Action.RIGHT:
        return x, z, heading + -turn_degrees * (math.pi / 180), False
    return x, z, heading, False


def oracle_action(house: House, field: GoalField, x: float, z: float, heading: float, forward: float,
                  turn_degrees: float, stop_distance: float = STOP_DISTANCE) -> Action:
    """The next primitive along the geodesic shortest path; STOP once within `stop_distance`.

    Every heading reachable by k turns is scored by where one forward step from it would land
    (distance to the path's next bend plus what remains after it, plus a small cost per turn);
    the best unblocked one is turned towards, or walked if it is the current heading. Scoring
    the landing spot keeps the choice stable from one step to the next (no left-right dithering).
    """
    if field.distance((x, z)) < stop_distance:
        return Action.STOP
    wp = field.waypoint((x, z))
    if wp is None:
        return Action.STOP  # unreachable goal: nothing better to do
    target, rest = wp
    n = int(math.ceil(180.0 / turn_degrees))
    ks = np.arange(-n, n + 1)
    hs = heading + ks * (turn_degrees * math.pi / 180)
    land = np.stack([x + np.cos(hs) * forward, z - np.sin(hs) * forward], 1)
    score = np.linalg.norm(land - target, axis=1) + rest + _TURN_COST * np.abs(ks)
    for i in np.argsort(score, kind="stable"):
        if not house.blocked(float(land[i, 0]), float(land[i, 1])):
            k = int(ks[i])
            return Action.FORWARD if k == 0 else Action.LEFT if k > 0 else Action.RIGHT
    return Action.STOP  # boxed in on every side


def rollout(house: House, field: GoalField, x: float, z: float, heading: float, forward: float,
            turn_degrees: float, budget: int = 500, stop_distance: float = STOP_DISTANCE) -> dict:
    """Follow the oracle from a pose: the VLN-CE ground-truth entry plus whether it stopped."""
    locations = [[x, 0.0, z]]
    actions: list[int] = []
    moves = forward_steps = 0
    stopped = False
    while True:
        a = oracle_action(house, field, x, z, heading, forward, turn_degrees, stop_distance)
        if a == Action.STOP:
            actions.append(ACTION_IDS[a])
            stopped = True
            break
        if moves >= budget:
            break
        actions.append(ACTION_IDS[a])
        x, z, heading, _ = step_pose(house, x, z, heading, a, forward, turn_degrees)
        moves += 1
        forward_steps += a == Action.FORWARD
        locations.append([x, 0.0, z])
    return {"locations": locations, "actions": actions, "forward_steps": int(forward_steps), "stopped": stopped}


def heading_to_quaternion(heading: float) -> list[float]:
    """MiniWorld heading (0 faces +x, LEFT increases it) -> habitat-style [x, y, z, w] about +y.

    habitat's agent looks along -z; a rotation by theta about +y turns -z into
    (-sin theta, 0, -cos theta), which is MiniWorld's (cos h, 0, -sin h) for theta = h - pi/2.
    """
    theta = heading - math.pi / 2
    return [0.0, math.sin(theta / 2), 0.0, math.cos(theta / 2)]


def quaternion_to_heading(q) -> float:
    x, y, z, w = (float(v) for v in q)
    theta = 2 * math.atan2(y, w)
    return theta + math.pi / 2


def stored_heading(heading: float) -> float:
    """A heading that survives the quaternion round trip bit for bit, so the ground truth rolled
    out from it starts exactly where the env (reading start_rotation) starts."""
    for _ in range(8):
        again = quaternion_to_heading(heading_to_quaternion(heading))
        if again == heading:
            break
        heading = again
    return heading
