"""harness=navharness: Algorithm 1 of the paper, "Goal-Verified Navigation".

One interaction, in this order: E chooses a batch -> the env executes it -> the execution
event is appended to r -> V judges the active goal on c^- (r without this judgment) -> the
judgment is appended to r -> the compression strategy may replace m and clear r (only on
verified completion) -> routing, in priority HALT > STOP > UPDATE_GOAL > CONTINUE. A goal
update resets p to empty and asks G with the post-update memory.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

from navharness.agents import Agents, AgentSettings
from navharness.harness import EpisodeContext, HarnessResult
from navharness.images import FrameArchive, ImagePolicy
from navharness.registry import ConfigError, register
from navharness.state import NavState, TrajectoryStep
from navharness.types import Action, ExecutionEvent, Feedback, FeedbackEvent


class Route(enum.Enum):
    HALT = "halt"  # the environment has terminated
    STOP = "stop"  # the stopping condition is verified
    UPDATE_GOAL = "update_goal"  # completed, or needs revision
    CONTINUE = "continue"


def route(terminated: bool, feedback: Feedback) -> Route:
    if terminated:
        return Route.HALT
    if feedback.stop:
        return Route.STOP
    if feedback.completed or feedback.needs_revision:
        return Route.UPDATE_GOAL
    return Route.CONTINUE


@dataclass
class NavHarnessConfig:
    name: str = "navharness"
    max_reply_retries: int = 2
    max_batch: int = 20
    temperature: float | None = None
    jpeg_quality: int = 85
    max_keyframes: int = 8
    goal_mode: str = "adaptive"  # adaptive: G after each update (the paper); fixed: one plan up front, never revised
    images: ImagePolicy = field(default_factory=ImagePolicy)


@register("harness", "navharness", config=NavHarnessConfig)
class NavHarness:
    def __init__(self, cfg: NavHarnessConfig):
        if cfg.goal_mode not in ("adaptive", "fixed"):
            raise ConfigError(f"harness.goal_mode must be adaptive or fixed, not {cfg.goal_mode!r}")
        self.cfg = cfg
        self.settings = AgentSettings(cfg.max_reply_retries, cfg.max_batch, cfg.temperature, cfg.images, cfg.max_keyframes)

    def check(self, memory, verifier) -> None:
        if getattr(memory.cfg, "compact", False):
            raise ConfigError("memory.compact=true is for harness=single_agent; NavHarness compresses with memory=goal")

    async def run(self, ctx: EpisodeContext) -> HarnessResult:
        env, memory, verifier, recorder = ctx.env, ctx.memory, ctx.verifier, ctx.recorder
        frames = FrameArchive(self.cfg.jpeg_quality)
        env.jpeg_quality = self.cfg.jpeg_quality  # encode on the env thread
        obs = await env.reset()
        state = NavState(ctx.episode.instruction, frames, frames.add(obs), moves_left=env.move_budget)
        agents = Agents(ctx.backbone, recorder, self.settings, turn_degrees=env.turn_degrees,
                        move_budget=env.move_budget, view=memory.view)
        ctx.frames = frames

        plan = await agents.plan(state) if self.cfg.goal_mode == "fixed" else None
        state.goal = plan[0] if plan else await agents.goal(state)  # (g_0, q_0) from o_0 and empty context
        recorder.event("goal", t=0, goal=state.goal)
        end = "max_interactions"
        while state.t < ctx.max_interactions and not state.terminated:
            act = await agents.act(state, verifier.self_report)  # a_t = E(x, g, q, o_t, (m, r), p_t)
            obs, record = await env.step(act.batch.actions)
            if act.batch.capped:
                record.reason = (record.reason + "; " if record.reason else "") + f"batch cut to {self.cfg.max_batch} primitives"
            before, after = state.current_frame, frames.add(obs)
            event = ExecutionEvent(state.t, state.goal, before, act.batch.actions, record, after, act.reasoning)
            state.recent.append(event)  # r^- = r + v_t
            state.current_frame, state.moves_left, state.terminated = after, record.moves_left, record.terminated
            feedback = await verifier.verify(state, agents, act)  # p = V(x, g, q, o_{t+1}, c^-)
            state.recent.append(FeedbackEvent(state.t, state.goal, feedback, after))  # r^+ = r^- + p
            state.trajectory.append(TrajectoryStep(record.executed, after))
            state.t += 1
            await memory.update(state, feedback, agents, recorder)  # compresses only on completion
            decision = route(state.terminated, feedback)
            recorder.event("route", t=state.t, route=decision.value, feedback=feedback)
            if decision is Route.HALT:
                end = "stop" if record.stopped else "budget"
                break
            if decision is Route.STOP:  # execute STOP through the Visuomotor Agent's actuator
                obs, record = await env.step([Action.STOP])
                state.trajectory.append(TrajectoryStep(record.executed, state.current_frame))
                state.terminated = True
                end = "stop"
                break
            if decision is Route.UPDATE_GOAL and plan is not None:  # fixed plan: advance on completion only
                if feedback.completed and state.goal.index + 1 < len(plan):
                    state.k += 1
                    state.goal, state.feedback = plan[state.goal.index + 1], None
                    recorder.event("goal", t=state.t, goal=state.goal)
                else:
                    state.feedback = feedback
            elif decision is Route.UPDATE_GOAL:
                state.k += 1
                state.goal = await agents.goal(state)  # sees the post-update (m, r)
                state.feedback = None  # p reset: earlier judgments stay in r or m
                recorder.event("goal", t=state.t, goal=state.goal)
            else:
                state.feedback = feedback
        return HarnessResult(decisions=len(recorder.decisions), stopped=end == "stop", end_reason=end)
