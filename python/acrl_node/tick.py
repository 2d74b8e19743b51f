"""The tick loop of a node that the loop's ticks drive, as the Rust runtime's ``tick::run``
runs the built-in roles: wait, answer the warm-up round, take the ticks in order and each
once, wait while the node says a tick's inputs are not complete, step it, wake the receivers,
report progress; at the end mark (or SIGTERM, SIGINT) write the results and linger.

A restarted or swapped-in node starts fresh: the ticks still in the tick topic's history
(64) are stepped again, which sends their samples again; the receivers keep, per tick, the
sample of the newest generation. A node whose step is a function of its inputs therefore
needs no state file."""

import iceoryx2 as iox2

from . import contract as c
from .messages import Header, RoleStatus


class TickNode:
    """What a node declares: its topics and payloads, and its policy (override the methods)."""

    #: (payload, topic) of the samples that are its ticks.
    ticks = None
    #: (payload, topic) of what it only reads, or None.
    reads = None
    #: (payload, topic) of what it sends.
    out = None
    #: Whether it follows the supervisor's announcements of the active sources.
    follows_sources = False
    #: Whether it is on the tick's path (it answers the warm-up round).
    echo_warmup = True
    #: Whether its samples' ``seq`` is the tick's (rewards); otherwise the step numbers them
    #: (feedback messages).
    seq_is_tick = True

    def take(self, sample) -> None:
        """Takes a sample of the read-only topic."""

    def on_sources(self, sources) -> None:
        """Takes the supervisor's announcement of the active sources."""

    def ready(self, tick) -> bool:
        """Whether tick ``tick`` (its sample) can be stepped now."""
        return True

    def step(self, tick):
        """Steps one tick: returns the sample to send, or a list of them; the loop stamps
        their headers."""
        raise NotImplementedError

    def results(self) -> dict:
        """What the node reports of its own at the end."""
        return {}


def run(node: TickNode, session=None) -> int:
    """Runs ``node`` until the run's end mark or a stop request; returns the next tick it
    would have stepped."""
    from .node import Session

    session = session or Session()
    try:
        return _loop(session, node)
    except BaseException:
        session.announce(RoleStatus.FAILED, 0)
        raise
    finally:
        session.close()


def _loop(session, node: TickNode) -> int:
    tick_type, tick_topic = node.ticks
    out_type, out_topic = node.out
    out = session.outbox(out_type, out_topic)
    ticks = session.inbox(tick_type, tick_topic)
    reads = session.inbox(*node.reads) if node.reads else None
    sources = session.inbox(*_sources()) if node.follows_sources else None
    refresh = session.listener("refresh")
    hops = {f"{tick_topic}-{session.role}": []}
    if reads:
        hops[f"{reads.topic}-{session.role}"] = []

    ws = iox2.WaitSetBuilder.new().signal_handling_mode(
        iox2.SignalHandlingMode.HandleTerminationRequests
    ).create(iox2.ServiceType.Ipc)
    guards = [ws.attach_notification(ticks.listener), ws.attach_notification(refresh)]
    if reads:
        guards.append(ws.attach_notification(reads.listener))
    if sources:
        guards.append(ws.attach_notification(sources.listener))

    session.announce(RoleStatus.READY, 0)
    next_tick = 0
    delivered = False
    pending = []
    try:
        while True:
            _, result = ws.wait_and_process()
            if result != iox2.WaitSetRunResult.AllEventsHandled:
                break
            if refresh.try_wait():
                out.refresh()
            for inbox in (ticks, reads, sources):
                if inbox:
                    inbox.drain_wakes()
            if sources:
                while (s := sources.receive()) is not None:
                    node.on_sources(s)
            if reads:
                while (s := reads.receive()) is not None:
                    if s.header.is_warmup():
                        continue
                    hops[f"{reads.topic}-{session.role}"].append(c.now_ns() - s.header.t_pub_ns)
                    node.take(s)
            while (s := ticks.receive()) is not None:
                h = s.header
                if h.is_warmup():
                    if node.echo_warmup:
                        out.send(_marker(out_type, h.seq, h.t_origin_ns, Header.WARMUP))
                        out.wake()
                    continue
                hops[f"{tick_topic}-{session.role}"].append(c.now_ns() - h.t_pub_ns)
                if h.is_end() or h.seq >= next_tick:
                    pending.append(s)
            while pending:
                s = pending[0]
                if s.header.is_end():
                    return _finish(session, node, next_tick, hops, refresh, out)
                if s.header.seq < next_tick:
                    pending.pop(0)
                    continue
                if not node.ready(s):
                    break
                pending.pop(0)
                produced = node.step(s)
                for sample in produced if isinstance(produced, list) else [produced]:
                    seq = s.header.seq if node.seq_is_tick else sample.header.seq
                    sample.header = Header(seq=seq, t_origin_ns=s.header.t_origin_ns, t_pub_ns=c.now_ns())
                    out.send(sample)
                # Woken after every tick, as the Rust runtime does: a publisher waits for a full
                # receiver, and a receiver not woken since it last drained would never drain it.
                out.wake()
                next_tick = s.header.seq + 1
                if delivered:
                    session.progress(s.header.seq)
                else:
                    # A swapped-in node says at once that it delivers, so the old one can go.
                    session.announce(RoleStatus.RUNNING, s.header.seq)
                    delivered = True
        return _finish(session, node, next_tick, hops, None, out)
    finally:
        for g in guards:
            g.delete()
        ws.delete()


def _finish(session, node, next_tick, hops, refresh, out) -> int:
    session.write_results(next_tick, hops, node.results())
    session.announce(RoleStatus.FINISHED, next_tick)
    if refresh is not None:
        # Its samples stay readable only while it lives: it waits to be let go.
        session.linger(refresh, [out])
    return next_tick


def _marker(payload, seq, t_origin_ns, flags):
    m = payload()
    m.header = Header(seq=seq, t_origin_ns=t_origin_ns, t_pub_ns=c.now_ns(), flags=flags)
    return m


def _sources():
    from .messages import Sources

    return Sources, "sources"
