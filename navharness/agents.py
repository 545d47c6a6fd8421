"""The four agents: Goal G, Visuomotor E, Verify V and Memory M.

Each agent is one prompt template (navharness/prompts/ROLE.md) plus a reader for its JSON
reply; every call goes through `navharness.calls.ask` (recorded, bounded retries). When a
reply stays unusable, each agent has a fallback that keeps the episode going.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

from navharness.backbone import Backbone
from navharness.calls import ask
from navharness.context import MessageBuilder, load_prompt, render_context
from navharness.images import ImagePolicy, select_frames
from navharness.parsing import ActionBatch, ReplyError, as_bool, as_text, parse_actions, parse_json_object
from navharness.recorder import EpisodeRecorder
from navharness.state import NavState, frames_of
from navharness.types import Action, Feedback, FeedbackEvent, Goal, Memory


@dataclass
class AgentSettings:
    max_reply_retries: int = 2  # extra attempts after a malformed reply
    max_batch: int = 20  # primitives per Visuomotor reply; longer batches are cut
    temperature: float | None = None  # None: the backbone's own setting
    images: ImagePolicy = field(default_factory=ImagePolicy)
    max_keyframes: int = 8  # memory keeps the newest keyframes


@dataclass
class ActReply:
    batch: ActionBatch
    observation: str = ""
    reasoning: str = ""
    assessment: dict[str, Any] | None = None  # verifier=self: the agent's own judgment
    goal_reached: bool | None = None  # verifier=none: the agent's claim


class Agents:
    def __init__(
        self,
        backbone: Backbone,
        recorder: EpisodeRecorder,
        settings: AgentSettings,
        *,
        turn_degrees: float,
        move_budget: int,
        view: Callable[[NavState], tuple[Memory, list]],
    ):
        self.backbone = backbone
        self.recorder = recorder
        self.settings = settings
        self.turn_degrees = turn_degrees
        self.move_budget = move_budget
        self.view = view  # the compression strategy's choice of visible history

    # -- the one call path -------------------------------------------------------------

    def _system(self, state: NavState, role: str, extra: str = "") -> dict[str, Any]:
        text = load_prompt(
            "system",
            instruction=state.instruction,
            turn_degrees=f"{self.turn_degrees:g}",
            move_budget=self.move_budget,
        )
        role_text = load_prompt(role, max_batch=self.settings.max_batch)
        return {"role": "system", "content": f"{text}\n\n{role_text}{extra}"}

    async def ask(self, role: str, state: NavState, messages: list[dict[str, Any]], frames: list[int],
                  read: Callable[[dict], Any], sample: int = 0, temperature: float | None = None):
        """One agent call whose reply must be a JSON object that `read` accepts; None on failure."""
        return await ask(
            self.backbone, self.recorder, role, messages, lambda c: read(parse_json_object(c.text)),
            max_reply_retries=self.settings.max_reply_retries, sample=sample,
            temperature=self.settings.temperature if temperature is None else temperature,
            t=state.t, goal=state.goal, feedback=state.feedback, memory=state.memory, frames=frames,
        )

    def _messages(self, state: NavState, role: str, *, goal: Goal | None, feedback: Feedback | None,
                  current: int | None, extra_system: str = "", recent=None, memory=None, trailer: str = ""):
        view_memory, view_recent = self.view(state)
        memory = view_memory if memory is None else memory
        recent = view_recent if recent is None else recent
        recent_frames = frames_of(recent)
        attached = select_frames(self.settings.images, current, memory.keyframes, recent_frames)
        builder = MessageBuilder(state.frames, attached)
        render_context(builder, memory, recent, goal, feedback, current)
        if trailer:
            builder.add(trailer)
        messages = [self._system(state, role, extra_system), {"role": "user", "content": builder.build()}]
        return messages, sorted(builder.placed)

    # -- G: the next local goal --------------------------------------------------------

    async def goal(self, state: NavState) -> Goal:
        messages, frames = self._messages(state, "goal", goal=None, feedback=None, current=state.current_frame,
                                  trailer="Propose the next local goal and its verification question.")

        def read(obj: dict) -> Goal:
            return Goal(
                index=state.k,
                text=as_text(obj.get("goal"), "goal", required=True),
                question=as_text(obj.get("question"), "question", required=True),
                is_final=as_bool(obj.get("is_final", False), "is_final"),
            )

        goal = await self.ask("goal", state, messages, frames, read)
        if goal is None:  # fallback: pursue the whole instruction, verified at its endpoint
            goal = Goal(state.k, "Follow the instruction to its endpoint.",
                        "Does the current view show the place where the instruction ends?", is_final=True)
        return goal

    async def plan(self, state: NavState) -> list[Goal]:
        """A fixed up-front decomposition of the instruction (the `goal_mode=fixed` ablation)."""
        messages, frames = self._messages(state, "plan", goal=None, feedback=None, current=state.current_frame,
                                          trailer="Split the instruction into its ordered local goals.")

        def read(obj: dict) -> list[Goal]:
            items = obj.get("goals")
            if not isinstance(items, list) or not items or not all(isinstance(i, dict) for i in items):
                raise ReplyError('"goals" must be a non-empty list of {"goal": ..., "question": ...}')
            goals = [Goal(k, as_text(i.get("goal"), "goal", required=True), as_text(i.get("question"), "question", required=True))
                     for k, i in enumerate(items[:30])]
            goals[-1].is_final = True
            return goals

        goals = await self.ask("plan", state, messages, frames, read)
        return goals or [Goal(0, "Follow the instruction to its endpoint.",
                              "Does the current view show the place where the instruction ends?", is_final=True)]

    # -- E: a batch of primitives ------------------------------------------------------

    async def act(self, state: NavState, self_report: str = "") -> ActReply:
        extra = "\n" + load_prompt(self_report) if self_report else ""
        messages, frames = self._messages(state, "visuomotor", goal=state.goal, feedback=state.feedback,
                                  current=state.current_frame, extra_system=extra,
                                  trailer="Choose the next movements.")

        def read(obj: dict) -> ActReply:
            reply = ActReply(
                batch=parse_actions(obj.get("actions"), self.settings.max_batch),
                observation=as_text(obj.get("observation"), "observation"),
                reasoning=as_text(obj.get("reasoning"), "reasoning"),
            )
            if self_report == "self_check":
                a = obj.get("assessment")
                if not isinstance(a, dict):
                    raise ReplyError('"assessment" must be an object with completed, needs_revision, stop, answer')
                reply.assessment = {
                    "completed": as_bool(a.get("completed"), "completed"),
                    "needs_revision": as_bool(a.get("needs_revision"), "needs_revision"),
                    "stop": as_bool(a.get("stop"), "stop"),
                    "answer": as_text(a.get("answer"), "answer"),
                }
            elif self_report == "claim":
                reply.goal_reached = as_bool(obj.get("goal_reached", False), "goal_reached")
            return reply

        reply = await self.ask("visuomotor", state, messages, frames, read)
        self.recorder.decision(state.t)
        return reply if reply is not None else ActReply(ActionBatch([]), reasoning="(no usable reply: no movement)")

    # -- V: judge the active goal from the observed outcome ----------------------------

    async def verify(self, state: NavState, sample: int = 0, temperature: float | None = None) -> Feedback:
        """Sees c^- = (m, r^-): r ends with the latest execution event, never this judgment."""
        messages, frames = self._messages(state, "verify", goal=state.goal, feedback=None, current=state.current_frame,
                                  trailer="Answer the verification question of the active goal.")

        def read(obj: dict) -> Feedback:
            answer = as_text(obj.get("answer"), "answer", required=True)
            parts = [answer, as_text(obj.get("evidence"), "evidence"), as_text(obj.get("next_step"), "next_step")]
            return Feedback(
                completed=as_bool(obj.get("completed"), "completed"),
                needs_revision=as_bool(obj.get("needs_revision"), "needs_revision"),
                stop=as_bool(obj.get("stop"), "stop"),
                text=" | ".join(p for p in parts if p),
            )

        feedback = await self.ask("verify", state, messages, frames, read, sample=sample, temperature=temperature)
        return feedback if feedback is not None else Feedback(text="verification failed: no usable reply", source="llm")

    # -- M: compress the completed segment ---------------------------------------------

    async def summarize(self, state: NavState, feedback: Feedback) -> Memory:
        """m+ = M(x, m-, H_b, g, q, p_b); H_b is the whole of r, the final feedback included."""
        segment = state.recent
        keyframe = _last_feedback_frame(segment, state.current_frame)
        keyframes = (state.memory.keyframes + [keyframe])[-self.settings.max_keyframes :]
        messages, frames = self._messages(state, "memory", goal=state.goal, feedback=feedback, current=None,
                                  memory=state.memory, recent=segment,
                                  trailer="Update the memory with the segment above.")

        def read(obj: dict) -> Memory:
            summary = as_text(obj.get("route_summary"), "route_summary", required=True, limit=4000)
            latest = as_text(obj.get("latest_goal"), "latest_goal", limit=2000)
            outcomes = obj.get("verification_outcomes", [])
            if not isinstance(outcomes, list):
                raise ReplyError('"verification_outcomes" must be a list of strings')
            text = summary + (f"\nLatest completed goal: {latest}" if latest else "")
            return Memory(text, [as_text(o, "verification_outcomes", limit=500) for o in outcomes][:50], keyframes)

        memory = await self.ask("memory", state, messages, frames, read)
        if memory is None:  # fallback: a mechanical record, so completion still compresses
            line = f"goal {state.goal.index} completed: {state.goal.text} ({feedback.text[:300]})"
            memory = Memory("\n".join(filter(None, [state.memory.route_summary, line])),
                            state.memory.verifications + [line], keyframes)
        return memory


def _last_feedback_frame(segment, default: int) -> int:
    for e in reversed(segment):
        if isinstance(e, FeedbackEvent):
            return e.frame
    return default


__all__ = ["Agents", "AgentSettings", "ActReply", "Action"]
