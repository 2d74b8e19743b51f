"""A node's session with its run: its iceoryx2 node in the run's domain, the run's folder and
configuration from the supervisor's info service, its announcements on the status service,
inboxes and outboxes opened as every acrl process opens them, and its results file. This is
the Python side of the Rust runtime's ``Session``."""

import ctypes
import io
import json
import os
import tomllib

import iceoryx2 as iox2
from hdrh.histogram import HdrHistogram

from . import contract as c
from .messages import Header, RoleStatus, RunInfo

#: How long a node waits for the supervisor's run info.
INFO_TIMEOUT_MS = 10_000
#: How often a node tells the supervisor how far it is, at most.
PROGRESS_EVERY_NS = 100_000_000
#: How long a finished node offers its samples again before it goes, at most.
LINGER_MS = 30_000
#: The version of the results file's layout (``results/<role>.json``).
RESULTS_SCHEMA = 1


class NodeError(Exception):
    """What went wrong, in words that name the run, the service or the file."""


def _domain_config():
    cfg = iox2.config.default()
    g = cfg.global_cfg
    root = os.environ.get(c.ROOT_VAR)
    if root:
        g.root_path = iox2.Path.new(root if root.endswith("/") else root + "/")
    prefix = os.environ.get(c.PREFIX_VAR)
    if prefix:
        g.prefix = iox2.FileName.new(prefix)
    return cfg


class Outbox:
    """A publisher on a topic with the notifier that wakes its receivers."""

    def __init__(self, session, payload, topic):
        svc = session.pubsub(payload, topic)
        self.topic = topic
        self.publisher = (
            svc.publisher_builder().backpressure_strategy(iox2.BackpressureStrategy.RetryUntilDelivered).create()
        )
        self.notifier = session.event(topic).notifier_builder().create()

    def send(self, sample) -> None:
        """Sends ``sample`` without waking the receivers (see :meth:`wake`)."""
        self.publisher.send_copy(sample)

    def wake(self) -> None:
        self.notifier.notify()

    def refresh(self) -> None:
        """Connects subscribers that appeared since the last send (they receive the history)
        and wakes them."""
        self.publisher.update_connections()
        self.notifier.notify()

    def close(self) -> None:
        self.publisher.delete()
        self.notifier.delete()


class Inbox:
    """A subscriber on a topic with the listener that wakes it."""

    def __init__(self, session, payload, topic, woken_by=None, buffer=c.LOOP_BUFFER):
        self.payload = payload
        self.topic = topic
        svc = session.pubsub(payload, topic)
        history = 1 if topic in c.LATEST_ONLY else min(c.LOOP_HISTORY, buffer)
        self.subscriber = svc.subscriber_builder().buffer_size(buffer).history_request(history).create()
        self.listener = session.event(woken_by or topic).listener_builder().create()

    def receive(self):
        """The next sample, copied out of shared memory, or ``None``."""
        sample = self.subscriber.receive()
        if sample is None:
            return None
        copy = self.payload.from_buffer_copy(sample.payload().contents)
        sample.delete()
        return copy

    def drain_wakes(self) -> None:
        self.listener.try_wait()

    def close(self) -> None:
        self.subscriber.delete()
        self.listener.delete()


class Session:
    """Joins run ``run`` as ``role`` (by default as the supervisor's environment says)."""

    def __init__(self, role=None, run=None, generation=None):
        iox2.set_log_level_from_env_or(iox2.LogLevel.Error)
        self.role = role or c.from_environment(c.ROLE_VAR)
        self.run = run or c.from_environment(c.RUN_VAR)
        self.generation = int(generation if generation is not None else c.from_environment(c.GENERATION_VAR, "0"))
        if self.role not in c.ROLES:
            raise NodeError(f"unknown role '{self.role}' (expected one of {', '.join(c.ROLES)})")
        self._ports = []
        self.node = (
            iox2.NodeBuilder.new()
            .config(_domain_config())
            .name(iox2.NodeName.new(c.node_name(self.run, self.role)))
            .signal_handling_mode(iox2.SignalHandlingMode.HandleTerminationRequests)
            .create(iox2.ServiceType.Ipc)
        )
        self._status_seq = 0
        self._announced_ns = 0
        info = self._run_info()
        self.dir = info.run_dir()
        self.epoch_ns = info.header.t_origin_ns
        path = os.path.join(self.dir, "config.toml")
        try:
            with open(path, "rb") as f:
                self.config = tomllib.load(f)
        except (OSError, tomllib.TOMLDecodeError) as e:
            raise NodeError(f"{path}: {e}") from e
        self.status = self.outbox(RoleStatus, "status")

    # Services, opened with the settings every acrl process uses.
    def pubsub(self, payload, topic):
        name = c.service_name(self.run, topic)
        builder = (
            self.node.service_builder(iox2.ServiceName.new(name))
            .publish_subscribe(payload)
            .enable_safe_overflow(topic in c.LOSSY)
            .history_size(c.HISTORY_LATEST_ONLY if topic in c.LATEST_ONLY else c.HISTORY)
            .subscriber_max_buffer_size(c.SUBSCRIBER_MAX_BUFFER_SIZE)
            .max_publishers(c.MAX_PUBLISHERS)
            .max_subscribers(c.MAX_SUBSCRIBERS)
            .max_nodes(c.MAX_NODES)
        )
        try:
            return builder.open_or_create()
        except iox2.PublishSubscribeOpenOrCreateError as e:
            raise NodeError(
                f"cannot open service {name} with payload {payload.type_name()} "
                f"({ctypes.sizeof(payload)} bytes): {e}; is acrl_node from the same release as acrl? "
                f"(acrl layouts | python -m acrl_node.layouts)"
            ) from e

    def event(self, topic):
        name = c.service_name(self.run, topic)
        try:
            return (
                self.node.service_builder(iox2.ServiceName.new(name))
                .event()
                .event_id_max_value(c.EVENT_ID_MAX_VALUE)
                .max_notifiers(c.MAX_EVENT_PORTS)
                .max_listeners(c.MAX_EVENT_PORTS)
                .max_nodes(c.MAX_NODES)
                .open_or_create()
            )
        except iox2.EventOpenOrCreateError as e:
            raise NodeError(f"cannot open event service {name}: {e}") from e

    def outbox(self, payload, topic) -> Outbox:
        out = Outbox(self, payload, topic)
        self._ports.append(out)
        return out

    def inbox(self, payload, topic, woken_by=None, buffer=c.LOOP_BUFFER) -> Inbox:
        inbox = Inbox(self, payload, topic, woken_by, buffer)
        self._ports.append(inbox)
        return inbox

    def listener(self, topic):
        listener = self.event(topic).listener_builder().create()
        self._ports.append(listener)
        return listener

    def _run_info(self) -> RunInfo:
        name = c.service_name(self.run, "info")
        exists = iox2.Service.does_exist(
            iox2.ServiceName.new(name),
            self.node.config,
            iox2.MessagingPattern.PublishSubscribe,
            iox2.ServiceType.Ipc,
        )
        if not exists:
            raise NodeError(f"no run named '{self.run}' is running (no service {name})")
        inbox = Inbox(self, RunInfo, "info", buffer=4)
        try:
            waited = 0
            while True:
                info = inbox.receive()
                if info is not None:
                    return info
                if waited >= INFO_TIMEOUT_MS:
                    raise NodeError(f"the supervisor of run '{self.run}' sent no run info")
                inbox.listener.timed_wait(iox2.Duration.from_millis(100))
                waited += 100
        finally:
            inbox.close()

    # Announcements to the supervisor.
    def announce(self, state: int, tick: int) -> None:
        now = c.now_ns()
        status = RoleStatus(
            header=Header(seq=self._status_seq, t_origin_ns=now, t_pub_ns=now),
            tick=tick,
            role=c.ROLES[self.role],
            pid=os.getpid(),
            state=state,
            generation=self.generation,
        )
        self._status_seq += 1
        self._announced_ns = now
        try:
            self.status.send(status)
            self.status.wake()
        except Exception:
            # Status is advisory: a full or missing supervisor must not stop the node.
            pass

    def progress(self, tick: int) -> None:
        if c.now_ns() - self._announced_ns >= PROGRESS_EVERY_NS:
            self.announce(RoleStatus.RUNNING, tick)

    def write_results(self, ticks: int, hops: dict, of_role: dict) -> None:
        """Writes ``latency/<hop>.hgrm`` for each hop (a list of ns) and
        ``results/<role>.json``, as every acrl role does."""
        latency = {}
        os.makedirs(os.path.join(self.dir, "latency"), exist_ok=True)
        for name, values in hops.items():
            h = HdrHistogram(1, 600 * 10**9, 3)
            for v in values:
                h.record_value(max(1, v))
            latency[name] = {
                "p50": h.get_value_at_percentile(50.0),
                "p90": h.get_value_at_percentile(90.0),
                "p99": h.get_value_at_percentile(99.0),
                "p999": h.get_value_at_percentile(99.9),
                "max": h.get_max_value(),
                "count": h.get_total_count(),
            }
            out = io.BytesIO()
            # Microseconds, as the other roles' .hgrm files.
            h.output_percentile_distribution(out, 5, 1000.0)
            _write_atomically(os.path.join(self.dir, "latency", f"{name}.hgrm"), out.getvalue())
        report = {
            "schema_version": RESULTS_SCHEMA,
            "role": self.role,
            "pid": os.getpid(),
            "generation": self.generation,
            "ticks": ticks,
            "latency_ns": latency,
            **of_role,
        }
        os.makedirs(os.path.join(self.dir, "results"), exist_ok=True)
        path = os.path.join(self.dir, "results", f"{self.role}.json")
        _write_atomically(path, json.dumps(report, indent=2).encode())

    def linger(self, refresh_listener, outboxes) -> None:
        """After the node's work: offers its samples again on each refresh event until the
        supervisor lets it go (SIGTERM) or for at most LINGER_MS."""
        ws = iox2.WaitSetBuilder.new().signal_handling_mode(
            iox2.SignalHandlingMode.HandleTerminationRequests
        ).create(iox2.ServiceType.Ipc)
        guard = ws.attach_notification(refresh_listener)
        left = LINGER_MS
        try:
            while left > 0:
                for out in outboxes:
                    out.refresh()
                start = c.now_ns()
                _, result = ws.wait_and_process_with_timeout(iox2.Duration.from_millis(left))
                refresh_listener.try_wait()
                if result != iox2.WaitSetRunResult.AllEventsHandled:
                    return
                left -= max(1, (c.now_ns() - start) // 1_000_000)
        finally:
            guard.delete()
            ws.delete()

    def close(self) -> None:
        """Releases every port and the node, so that nothing of it stays in shared memory."""
        for port in reversed(self._ports):
            if isinstance(port, (Inbox, Outbox)):
                port.close()
            else:
                port.delete()
        self._ports.clear()
        # The binding's Node has no delete(): it goes when its last reference does.
        del self.node


def _write_atomically(path: str, data: bytes) -> None:
    """Writes `path` so that a reader sees the old file or the new one, never a part: as acrl's
    own roles do, a hidden temporary file in the same folder, synced, renamed, the folder synced."""
    folder, name = os.path.split(path)
    tmp = os.path.join(folder, f".{name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise
    fd = os.open(folder or ".", os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
