"""A teacher of your own: ``serve(teacher)`` runs ``teacher(joint_state) -> presses`` as the
run's human feedback node, in place of the simulated teacher. ``presses`` is a list of values
``r_h`` (``feedback.positive`` and ``feedback.negative`` in the configuration are the keys'),
each for every joint, or of ``(r_h, joint)`` pairs for one joint each, given on seeing tick
``k`` and due on tick ``k + 1``. After each tick the node marks every
press due at or before ``k + 1`` as sent, so that in lockstep the reward process knows when a
tick's presses are complete: the run stays reproducible to the bit."""

from .messages import ALL_JOINTS, Header, HumanFeedback, JointState
from .tick import TickNode, run

#: The run's resolved configuration, once ``serve`` has joined the run.
config = {}


class TeacherNode(TickNode):
    ticks = (JointState, "joint_state")
    out = (HumanFeedback, "feedback")
    echo_warmup = False
    seq_is_tick = False

    def __init__(self, fn, session):
        self.fn = fn
        self.generation = session.generation
        # This process numbers its messages afresh: receivers order them by generation first.
        self.seq = 0
        self.presses = 0

    def _message(self, kind, due, value, joint=ALL_JOINTS):
        m = HumanFeedback(
            due_tick=due,
            value=value,
            kind=kind,
            source=HumanFeedback.TEACHER,
            generation=self.generation,
            joint=joint,
        )
        m.header = Header(seq=self.seq)
        self.seq += 1
        return m

    def step(self, js):
        due = js.header.seq + 1
        sent = []
        for p in self.fn(js) or []:
            value, joint = (p[0], int(p[1])) if isinstance(p, (tuple, list)) else (p, ALL_JOINTS)
            sent.append(self._message(HumanFeedback.PRESS, due, float(value), joint))
        self.presses += len(sent)
        # The presses come before the mark that says they are complete.
        return sent + [self._message(HumanFeedback.CLOSED, due, 0.0)]

    def results(self) -> dict:
        return {"presses": self.presses}


def serve(fn) -> int:
    """Runs ``fn`` as the feedback node of the run the supervisor started this process for."""
    global config
    from .node import Session

    session = Session()
    config = session.config
    return run(TeacherNode(fn, session), session)
