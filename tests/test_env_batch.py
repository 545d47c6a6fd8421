"""The batch semantics every environment shares (navharness.env.execute_batch)."""

from navharness.env import MoveCounter, execute_batch
from navharness.types import Action

F, L, R, S = Action.FORWARD, Action.LEFT, Action.RIGHT, Action.STOP


def run(batch, counter, blocked=()):
    moved = []

    def move(action):
        moved.append(action)
        return len(moved) - 1 in blocked

    return execute_batch(batch, counter, move), moved


def test_realized_prefix_stops_at_stop_and_stop_is_free():
    counter = MoveCounter(10)
    rec, moved = run([F, L, S, F, R], counter)
    assert rec.executed == [F, L, S] and moved == [F, L] and rec.stopped and rec.terminated
    assert rec.moves_used == 2 and rec.moves_left == 8 and "not executed" in rec.reason
    rec, moved = run([F], counter)
    assert rec.executed == [] and moved == [] and rec.reason == "the episode is over"


def test_last_budgeted_move_ends_the_episode_at_once():
    counter = MoveCounter(3)
    rec, moved = run([F, F, F, S], counter)
    assert rec.executed == [F, F, F] and not rec.stopped and rec.terminated and rec.moves_left == 0
    assert rec.reason == "movement budget exhausted"


def test_collisions_index_the_blocked_forwards():
    rec, _ = run([F, L, F, F], MoveCounter(10), blocked={0, 1, 3})
    assert rec.collisions == [0, 3]  # a turn cannot be blocked; a blocked forward still costs a move
    assert rec.moves_used == 4


def test_zero_budget_is_over_before_it_starts():
    rec, moved = run([S], MoveCounter(0))
    assert rec.executed == [] and rec.terminated and not rec.stopped
