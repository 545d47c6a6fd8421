"""VLN-CE metrics against hand-computed values (goal distance stubbed as euclidean)."""

import math

import pytest

from navharness.metrics import METRIC_KEYS, aggregate, dedup_positions, ndtw, vlnce_metrics


def to(goal):
    return lambda p: math.dist(p, goal)


def line(*xs):
    return [(float(x), 0.0, 0.0) for x in xs]


def test_keys():
    m = vlnce_metrics(line(0, 1), True, to((1, 0, 0)), line(0, 1))
    assert tuple(m) == METRIC_KEYS


def test_straight_line_equal_to_reference():
    pos = line(0, 0.5, 1, 1.5, 2)
    m = vlnce_metrics(pos, True, to((4.5, 0, 0)), pos)
    assert m["ne"] == pytest.approx(2.5)
    assert m["sr"] == 1 and m["osr"] == 1
    assert m["pl"] == pytest.approx(2.0)
    assert m["spl"] == pytest.approx(1.0)  # d0 = 4.5 >= PL = 2
    assert m["ndtw"] == pytest.approx(1.0) and m["sdtw"] == pytest.approx(1.0)
    assert m["steps"] == 5  # 4 moves + STOP


def test_detour_spl_and_ndtw():
    # d0 = 4; path 2.5 up then 4 across: PL = 6.5, NE = 2.5
    pos = [(0, 0, 0), (0, 0, 2.5), (4, 0, 2.5)]
    ref = [(0, 0, 0), (4, 0, 0)]
    m = vlnce_metrics(pos, True, to((4, 0, 0)), ref)
    assert m["sr"] == 1
    assert m["pl"] == pytest.approx(6.5)
    assert m["spl"] == pytest.approx(4 / 6.5)
    # best warping: (0,0) (1,0) (2,1) costs 0 + 2.5 + 2.5 = 5
    assert m["ndtw"] == pytest.approx(math.exp(-5 / (2 * 3.0)))
    assert m["sdtw"] == pytest.approx(m["ndtw"])


def test_no_stop_scores_zero_even_at_goal():
    pos = line(0, 1, 2, 3)
    m = vlnce_metrics(pos, False, to((3, 0, 0)), pos)
    assert m["ne"] == 0 and m["osr"] == 1
    assert m["sr"] == 0 and m["spl"] == 0 and m["sdtw"] == 0
    assert m["ndtw"] == pytest.approx(1.0)
    assert m["steps"] == 3  # no STOP to count


def test_exactly_success_distance_is_not_success():
    m = vlnce_metrics(line(0, 1.5), True, to((4.5, 0, 0)), line(0, 4.5))
    assert m["ne"] == 3.0
    assert m["sr"] == 0 and m["osr"] == 0


def test_osr_from_an_earlier_position():
    # passes within 1 m of the goal, ends 4 m away
    m = vlnce_metrics(line(0, 5, 9), True, to((6, 0, 0)), line(0, 6))
    assert m["osr"] == 1 and m["sr"] == 0 and m["ne"] == 3.0


def test_stop_at_start():
    m = vlnce_metrics([(0, 0, 0)], True, to((2, 0, 0)), [(0, 0, 0), (3, 0, 0)])
    assert m["pl"] == 0 and m["sr"] == 1 and m["spl"] == m["sr"]
    assert m["steps"] == 1
    # one point against two: 0 + 3
    assert m["ndtw"] == pytest.approx(math.exp(-3 / (2 * 3.0)))
    far = vlnce_metrics([(0, 0, 0)], True, to((5, 0, 0)), [(0, 0, 0)])
    assert far["sr"] == 0 and far["spl"] == 0


def test_stop_at_start_on_the_goal_has_spl_one():
    m = vlnce_metrics([(1, 0, 0)], True, to((1, 0, 0)), [(1, 0, 0)])
    assert m["spl"] == 1.0 and m["ndtw"] == 1.0


def test_collisions_and_turns_add_no_dtw_points():
    # blocked FORWARDs and turns leave the position unchanged
    pos = line(0, 0.25, 0.25, 0.25, 0.25)
    assert dedup_positions(pos) == line(0, 0.25)
    m = vlnce_metrics(pos, True, to((1, 0, 0)), line(0, 0.25))
    assert m["pl"] == pytest.approx(0.25)
    assert m["ndtw"] == pytest.approx(1.0)
    assert m["steps"] == 5  # every primitive counts, blocked or not, plus STOP


def test_revisits_are_kept():
    pos = line(0, 1, 0)
    assert dedup_positions(pos) == pos  # only consecutive repeats are dropped
    m = vlnce_metrics(pos, True, to((0, 0, 0)), line(0, 1))
    assert m["pl"] == pytest.approx(2.0)
    # best warping (0,0) (1,1) (2,1): 0 + 0 + 1
    assert m["ndtw"] == pytest.approx(math.exp(-1 / (2 * 3.0)))
    # d0 = 0 < PL: SPL = 0 / 2
    assert m["sr"] == 1 and m["spl"] == 0


def test_parallel_offset_ndtw():
    q = [(0, 0, 0), (1, 0, 0)]
    r = [(0, 1, 0), (1, 1, 0)]
    assert ndtw(q, r) == pytest.approx(math.exp(-2 / (2 * 3.0)))


def test_start_distance_override():
    pos = line(0, 1, 2)
    assert vlnce_metrics(pos, True, to((2, 0, 0)), pos, start_distance=1.0)["spl"] == pytest.approx(0.5)
    assert vlnce_metrics(pos, True, to((2, 0, 0)), pos, start_distance=5.0)["spl"] == pytest.approx(1.0)


def test_success_distance_parameter():
    m = vlnce_metrics(line(0, 1), True, to((1.1, 0, 0)), line(0, 1), success_distance=0.2)
    assert m["sr"] == 1
    m = vlnce_metrics(line(0, 1), True, to((1.5, 0, 0)), line(0, 1), success_distance=0.2)
    assert m["sr"] == 0


def test_empty_inputs_raise():
    with pytest.raises(ValueError):
        vlnce_metrics([], True, to((0, 0, 0)), line(0))
    with pytest.raises(ValueError):
        vlnce_metrics(line(0), True, to((0, 0, 0)), [])


def test_aggregate_plain_means():
    recs = [{"sr": 1.0, "ne": 2.0, "id": "a"}, {"sr": 0.0, "ne": 4.0, "id": "b", "ok": True}]
    assert aggregate(recs) == {"sr": 0.5, "ne": 3.0, "ok": 1.0}
    assert aggregate([]) == {}
