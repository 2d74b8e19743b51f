"""A reward source of your own: ``serve(reward)`` runs ``reward(joint_state, presses)`` as the
run's reward node. ``joint_state.theta[j]`` and ``joint_state.target[j]`` are joint ``j``'s
angle and target, for ``j < joint_state.joints``. ``presses`` are the key presses due on this
tick (usually none): each is its value ``r_h`` (a float) with ``.joint``, the joint it is
about, or ``None`` for every joint. The function returns one float for every joint, or a
list of one float per joint. In lockstep with the simulated teacher a tick waits until the
teacher has closed it, so every press lands on the tick it would land on in-process."""

import math
import sys

from . import contract as c
from .messages import ALL_JOINTS, MAX_JOINTS, HumanFeedback, JointState, Reward
from .tick import TickNode, run


class Press(float):
    """A key press: its value ``r_h``, and ``joint``, the joint it is about (``None``: all)."""

    def __new__(cls, value, joint):
        p = super().__new__(cls, value)
        p.joint = None if joint == ALL_JOINTS else joint
        return p

#: The run's resolved configuration (its ``config.toml`` as a dict), once ``serve`` has
#: joined the run: ``config["reward"]["threshold"]`` is the task's threshold.
config = {}


class RewardNode(TickNode):
    ticks = (JointState, "joint_state")
    reads = (HumanFeedback, "feedback")
    out = (Reward, "reward")
    follows_sources = True

    def __init__(self, fn, session):
        self.fn = fn
        self.generation = session.generation
        run_cfg = session.config.get("run", {})
        self.lockstep = run_cfg.get("mode", "lockstep") == "lockstep"
        self.human = c.HUMAN_SOURCES.get(run_cfg.get("human", "teacher"), 0)
        # Presses not yet due: (due tick, value); every press due at or before
        # closed_through has arrived; the newest feedback message taken: (generation, seq).
        self.presses = []
        self.closed_through = None
        # What the feedback process before the newest had closed (see take).
        self.closed_before = None
        self.seen = None
        self.next_tick = 0
        self.presses_used = 0
        self.refused = 0

    def on_sources(self, s) -> None:
        self.human = s.human_source

    def take(self, f) -> None:
        if self.seen is not None:
            g, seq = self.seen
            if f.generation < g or (f.generation == g and f.header.seq <= seq):
                return
            if f.generation > g:
                # A newer feedback process sends again what the older one had sent: its
                # presses replace the older one's, and those of ticks already rewarded are
                # not counted twice.
                keep = f.due_tick
                self.presses = [p for p in self.presses if p[0] < keep or p[0] == HumanFeedback.NEXT_TICK]
                closed = [c for c in (self.closed_through, self.closed_before) if c is not None]
                self.closed_before = max(closed) if closed else None
                self.closed_through = None
        self.seen = (f.generation, f.header.seq)
        live = f.due_tick == HumanFeedback.NEXT_TICK
        rewarded = f.due_tick < self.next_tick and self.closed_before is not None and f.due_tick <= self.closed_before
        if f.kind == HumanFeedback.PRESS and not live and rewarded:
            return
        if f.kind == HumanFeedback.PRESS:
            self.presses.append((f.due_tick, Press(f.value, f.joint)))
        elif f.kind == HumanFeedback.CLOSED:
            self.closed_through = max(self.closed_through or 0, f.due_tick)

    def ready(self, js) -> bool:
        marks_due = self.lockstep and self.human == c.HUMAN_SOURCES["teacher"]
        return not marks_due or (self.closed_through is not None and self.closed_through >= js.header.seq)

    def step(self, js):
        k = js.header.seq
        self.next_tick = k + 1
        due = [v for d, v in self.presses if d == HumanFeedback.NEXT_TICK or d <= k]
        self.presses = [(d, v) for d, v in self.presses if not (d == HumanFeedback.NEXT_TICK or d <= k)]
        self.presses_used += len(due)
        joints = max(1, min(js.joints, MAX_JOINTS))
        given = self.fn(js, due)
        totals = [float(v) for v in given] if hasattr(given, "__len__") else [float(given)] * joints
        if len(totals) != joints:
            raise ValueError(f"the reward function gave {len(totals)} rewards for {joints} joints on tick {k}")
        if not all(math.isfinite(t) for t in totals):
            if not self.refused:
                shown = totals[0] if len(totals) == 1 else totals
                print(
                    f"acrl_node: the reward function returned {shown} on tick {k}: "
                    "the learner skips the updates of such ticks",
                    file=sys.stderr,
                    flush=True,
                )
            self.refused += 1
        r = Reward(
            presses=len(due),
            source=Reward.EXTERNAL_SOURCE,
            generation=self.generation,
            joints=joints,
        )
        for j, t in enumerate(totals):
            r.total[j] = t
            r.env[j] = t
        return r

    def results(self) -> dict:
        return {"presses": self.presses_used, "source": "exec", "non_finite": self.refused}


def serve(fn) -> int:
    """Runs ``fn`` as the reward node of the run the supervisor started this process for."""
    from .node import Session

    global config
    session = Session()
    config = session.config
    return run(RewardNode(fn, session), session)
