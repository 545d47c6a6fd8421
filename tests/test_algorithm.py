"""Algorithm 1's invariants, checked on a corridor env with a scripted backbone."""

from __future__ import annotations



from navharness import registry
from navharness.harness import AsyncEpisodeEnv, EpisodeContext
from navharness.images import ImagePolicy
from navharness.plugins.backbones.scripted import ScriptedBackbone
from navharness.plugins.harnesses.navharness import NavHarness, NavHarnessConfig, Route, route
from navharness.recorder import EpisodeRecorder
from navharness.images import FrameArchive
from navharness.plugins.memory.truncate import Truncate, TruncateConfig
from navharness.state import NavState
from navharness.types import Action, ExecutionEvent, ExecutionRecord, Feedback, FeedbackEvent, Goal

from fakes import LineEnv, LineEnvConfig, LineEpisode


def text_of(messages) -> str:
    out = []
    for m in messages:
        content = m["content"]
        out += [content] if isinstance(content, str) else [p["text"] for p in content if p["type"] == "text"]
    return "\n".join(out)


class Script:
    """Per-role reply lists; the last reply of a role repeats. Counts calls per role."""

    def __init__(self, **replies):
        self.replies = replies
        self.count: dict[str, int] = {}

    def __call__(self, role, messages):
        i = self.count.get(role, 0)
        self.count[role] = i + 1
        replies = self.replies[role]
        reply = replies[min(i, len(replies) - 1)]
        return reply(i) if callable(reply) else reply


def goal(i):
    return {"progress": "start", "goal": f"GOAL-{i}", "question": f"QUESTION-{i}?", "is_final": False}


def verdict(completed=False, revise=False, stop=False):
    def make(i):
        return {"answer": f"VERDICT-{i}", "evidence": "seen", "completed": completed, "needs_revision": revise,
                "stop": stop, "next_step": "go on"}
    return make


FORWARD2 = {"observation": "corridor", "reasoning": "ahead", "actions": [{"action": "FORWARD", "count": 2}]}
MEMORY = lambda i: {"route_summary": f"ROUTE-SUMMARY-{i}", "latest_goal": "walked", "verification_outcomes": [f"OUTCOME-{i}"]}  # noqa: E731


class Spy:
    """Wraps a compression strategy; snapshots (m, r) after every update."""

    def __init__(self, inner):
        self.inner = inner
        self.after: list[tuple[dict, list]] = []

    def view(self, state):
        return self.inner.view(state)

    async def update(self, state, feedback, agents, recorder):
        await self.inner.update(state, feedback, agents, recorder)
        self.after.append((state.memory.snapshot(), list(state.recent)))


async def run_nav(script, memory="goal", verifier="llm", max_interactions=10, budget=500, **harness):
    cfg = LineEnvConfig(move_budget=budget)
    episode = LineEnv(cfg).episodes()[0]
    env = LineEpisode(episode, cfg)
    backbone = ScriptedBackbone(responder=script)
    recorder = EpisodeRecorder("0", "attempt")
    spy = Spy(registry.build("memory", {"name": memory}))
    ctx = EpisodeContext(episode, AsyncEpisodeEnv(env, None), backbone, recorder, max_interactions, 0,
                         memory=spy, verifier=registry.build("verifier", {"name": verifier}))
    result = await NavHarness(NavHarnessConfig(**harness)).run(ctx)
    return result, backbone, env, recorder, spy


def requests(backbone, role):
    return [text_of(m) for r, m in backbone.requests if r == role]


def test_routing_priority():
    assert route(True, Feedback(completed=True, stop=True)) is Route.HALT
    assert route(False, Feedback(completed=True, needs_revision=True, stop=True)) is Route.STOP
    assert route(False, Feedback(completed=True)) is Route.UPDATE_GOAL
    assert route(False, Feedback(needs_revision=True)) is Route.UPDATE_GOAL
    assert route(False, Feedback()) is Route.CONTINUE


async def test_verify_never_sees_its_own_judgment():
    script = Script(goal=[goal], visuomotor=[FORWARD2], verify=[verdict()])
    _, backbone, *_ = await run_nav(script, memory="none", max_interactions=4)
    seen = requests(backbone, "verify")
    assert len(seen) == 4
    for i, text in enumerate(seen):
        assert f"VERDICT-{i}" not in text  # the judgment being generated
        assert all(f"VERDICT-{j}" in text for j in range(i))  # earlier judgments stay in r
        assert f"[interaction {i}] goal 0" in text  # ... and the new execution event is there


async def test_update_order_execute_verify_memory_route():
    script = Script(goal=[goal], visuomotor=[FORWARD2], verify=[verdict(completed=True)], memory=[MEMORY])
    _, backbone, env, recorder, spy = await run_nav(script, max_interactions=1)
    roles = [r for r, _ in backbone.requests]
    assert roles == ["goal", "visuomotor", "verify", "memory", "goal"]
    # the verify request saw the execution of this interaction (new view = frame 1)
    assert "new view frame 1" in requests(backbone, "verify")[0]
    assert env.steps_log == [[Action.FORWARD, Action.FORWARD]]


async def test_memory_unchanged_and_history_grows_without_completion():
    # not done, revision, not done, revision, then completion at interaction 4
    verdicts = [verdict(), verdict(revise=True), verdict(), verdict(revise=True), verdict(completed=True), verdict()]
    script = Script(goal=[goal], visuomotor=[FORWARD2], verify=verdicts, memory=[MEMORY])
    _, backbone, _, _, spy = await run_nav(script, max_interactions=6)
    before = spy.after[:4]
    for (mem, recent), (next_mem, next_recent) in zip(before, before[1:]):
        assert next_mem == mem == {"route_summary": "", "verifications": [], "keyframes": []}
        assert next_recent[: len(recent)] == recent and len(next_recent) == len(recent) + 2  # r only grows
    # revisions changed the goal without compressing: events of goals 0 and 1 are both still in r
    assert {e.goal.index for e in spy.after[3][1]} == {0, 1}
    mem, recent = spy.after[4]
    assert mem["route_summary"].startswith("ROUTE-SUMMARY-0") and recent == []  # completion compressed
    assert mem["keyframes"] == [5]  # the frame that was verified at the completion
    assert len(spy.after[5][1]) == 2


async def test_goal_update_resets_feedback_and_sees_post_update_memory():
    verdicts = [verdict(), verdict(completed=True), verdict()]
    script = Script(goal=[goal], visuomotor=[FORWARD2], verify=verdicts, memory=[MEMORY])
    _, backbone, *_ = await run_nav(script, max_interactions=3)
    goals, acts = requests(backbone, "goal"), requests(backbone, "visuomotor")
    assert "ROUTE-SUMMARY-0" in goals[1]  # the new goal is asked with the updated memory
    assert "[interaction 0]" not in goals[1]  # ... and the summarised segment is gone
    assert "Latest verification feedback" in acts[1] and "VERDICT-0" in acts[1]  # p kept while goal persists
    assert "Latest verification feedback" not in acts[2]  # p reset after the update
    assert "GOAL-1" in acts[2]


async def test_revision_keeps_raw_history_for_the_next_goal():
    script = Script(goal=[goal], visuomotor=[FORWARD2], verify=[verdict(revise=True), verdict()])
    _, backbone, *_ = await run_nav(script, max_interactions=2)
    goals = requests(backbone, "goal")
    assert "[interaction 0]" in goals[1] and "VERDICT-0" in goals[1]
    assert [r for r, _ in backbone.requests].count("memory") == 0


async def test_verified_stop_executes_stop_and_nothing_after():
    script = Script(goal=[goal], visuomotor=[FORWARD2], verify=[verdict(), verdict(completed=True, stop=True)], memory=[MEMORY])
    result, backbone, env, *_ = await run_nav(script, max_interactions=10)
    assert env.steps_log[-1] == [Action.STOP] and len(env.steps_log) == 3
    assert result.stopped and result.end_reason == "stop"
    assert env.evaluate()["steps"] == 5  # 4 forwards + STOP


async def test_no_primitive_after_stop_in_a_batch():
    batch = {"observation": "", "reasoning": "", "actions": ["FORWARD x2", "STOP", "FORWARD x3"]}
    script = Script(goal=[goal], visuomotor=[batch], verify=[verdict()])
    result, backbone, env, *_ = await run_nav(script, max_interactions=10)
    assert env.steps_log == [[Action.FORWARD, Action.FORWARD, Action.STOP]]
    assert result.end_reason == "stop" and len(requests(backbone, "visuomotor")) == 1


async def test_movement_budget_ends_the_episode():
    batch = {"observation": "", "reasoning": "", "actions": [{"action": "FORWARD", "count": 3}]}
    script = Script(goal=[goal], visuomotor=[batch], verify=[verdict()])
    result, backbone, env, *_ = await run_nav(script, max_interactions=50, budget=5)
    assert result.end_reason == "budget" and not result.stopped
    assert len(env.positions) - 1 == 5 and len(requests(backbone, "visuomotor")) == 2


async def test_interaction_bound_is_distinct_from_budget():
    script = Script(goal=[goal], visuomotor=[FORWARD2], verify=[verdict()])
    result, backbone, env, recorder, _ = await run_nav(script, max_interactions=3, budget=500)
    assert result.end_reason == "max_interactions" and result.decisions == 3
    assert len(env.positions) - 1 == 6


async def test_malformed_replies_are_retried_then_recorded():
    script = Script(goal=[goal], visuomotor=["not json at all", '{"actions": [{"action": "JUMP"}]}', FORWARD2],
                    verify=[verdict()])
    result, backbone, env, recorder, _ = await run_nav(script, max_interactions=2)
    vm = [c for c in recorder.calls if c["role"] == "visuomotor"]
    assert [c["attempt"] for c in vm[:3]] == [0, 1, 2]
    assert "no JSON object" in vm[0]["error"] and "unknown action 'JUMP'" in vm[1]["error"] and vm[2]["error"] is None
    retry_text = text_of(backbone.requests[2][1])
    assert "could not be used" in retry_text  # the model was told what was wrong
    assert env.steps_log[0] == [Action.FORWARD, Action.FORWARD]


async def test_failed_calls_never_crash_the_episode():
    script = Script(goal=["garbage"], visuomotor=["garbage"], verify=["garbage"])
    result, backbone, env, recorder, _ = await run_nav(script, max_interactions=2, max_reply_retries=1)
    assert result.end_reason == "max_interactions"
    assert all(c["error"] for c in recorder.calls) and len(recorder.calls) == 2 + 2 * 2 * 2
    assert env.steps_log == [[], []]  # nothing usable: no movement


async def test_self_and_none_verifiers_make_no_verify_call():
    act = dict(FORWARD2, assessment={"completed": True, "needs_revision": False, "stop": False, "answer": "yes"})
    script = Script(goal=[goal], visuomotor=[act], memory=[MEMORY])
    _, backbone, *_ = await run_nav(script, verifier="self", max_interactions=2)
    roles = [r for r, _ in backbone.requests]
    assert "verify" not in roles and roles.count("memory") == 2 and roles.count("goal") == 3
    assert '"assessment"' in backbone.requests[1][1][0]["content"]  # the self-check instruction was given

    claim = dict(FORWARD2, goal_reached=False)
    script = Script(goal=[goal], visuomotor=[claim])
    _, backbone, *_ = await run_nav(script, verifier="none", max_interactions=2)
    assert [r for r, _ in backbone.requests] == ["goal", "visuomotor", "visuomotor"]


async def test_vote_takes_the_majority():
    script = Script(goal=[goal], visuomotor=[FORWARD2],
                    verify=[verdict(completed=True), verdict(), verdict(completed=True), verdict()], memory=[MEMORY])
    _, backbone, _, _, spy = await run_nav(script, verifier="vote", max_interactions=1)
    assert [r for r, _ in backbone.requests].count("verify") == 3
    assert spy.after[0][0]["route_summary"].startswith("ROUTE-SUMMARY")  # 2 of 3 voted complete


def test_truncate_view_keeps_whole_interactions():
    g = Goal(0, "g", "q")
    state = NavState("x", FrameArchive(), 0)
    for t in range(4):
        state.recent += [ExecutionEvent(t, g, t, [], ExecutionRecord([], []), t + 1),
                         FeedbackEvent(t, g, Feedback(), t + 1)]
    _, visible = Truncate(TruncateConfig(keep_last=2)).view(state)
    assert [e.t for e in visible] == [2, 2, 3, 3] and isinstance(visible[0], ExecutionEvent)
    assert len(state.recent) == 8  # the state itself is never cut
    _, visible = Truncate(TruncateConfig(keep_last=None, token_budget=1)).view(state)
    assert [e.t for e in visible] == [3, 3]  # the newest interaction always stays
    _, visible = Truncate(TruncateConfig(keep_last=None, token_budget=10**6)).view(state)
    assert len(visible) == 8


async def test_images_attached_by_policy_only():
    script = Script(goal=[goal], visuomotor=[FORWARD2], verify=[verdict()])
    _, backbone, *_ = await run_nav(script, memory="none", max_interactions=4,
                                    images=ImagePolicy(current=True, keyframes=True, recent_frames=1, max_images=8))
    last_vm = [m for r, m in backbone.requests if r == "visuomotor"][-1]
    parts = last_vm[1]["content"]
    n_images = sum(p["type"] == "image_url" for p in parts)
    assert n_images == 2  # current view + one recent frame
    text = text_of(last_vm)
    assert "frame 0 (not attached)" in text and "frame 3 (attached):" in text


async def test_fixed_plan_advances_only_on_completion_and_never_regenerates():
    plan = {"goals": [{"goal": "PLANNED-0", "question": "q0"}, {"goal": "PLANNED-1", "question": "q1"}]}
    verdicts = [verdict(revise=True), verdict(completed=True), verdict()]
    script = Script(plan=[plan], visuomotor=[FORWARD2], verify=verdicts, memory=[MEMORY])
    _, backbone, *_ = await run_nav(script, max_interactions=3, goal_mode="fixed")
    roles = [r for r, _ in backbone.requests]
    assert roles.count("plan") == 1 and "goal" not in roles
    acts = requests(backbone, "visuomotor")
    assert "PLANNED-0" in acts[0] and "PLANNED-0" in acts[1]  # a revision does not change a fixed goal
    assert "VERDICT-0" in acts[1]  # ... and its feedback stays active
    assert "PLANNED-1" in acts[2] and "final goal" in acts[2] and "Latest verification feedback" not in acts[2]
