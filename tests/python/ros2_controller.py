"""A simulated ros2_control arm on Zenoh, written apart from acrl, for `acrl run --arm ros2:`:
it does what a forward position controller and a joint_state_broadcaster on mock hardware do
under rmw_zenoh, with the Python `eclipse-zenoh` package and rosbags' CDR and type hashes
standing for ROS 2.

- `CONTROLLER/commands` (`std_msgs/msg/Float64MultiArray`): one goal per joint, in the
  `--joints` order; the mock hardware is where it was last commanded (ros2_control's
  `mock_components/GenericSystem` without a command delay). A command of another length is
  rejected and counted, as the controller rejects it.
- `/joint_states` (`sensor_msgs/msg/JointState`) at `--rate` Hz, every joint by name.

It listens on `--listen` (as rmw_zenoh's router does on 7447), announces both nodes in the
ROS 2 graph by liveliness tokens, and prints a JSON line every `--report` seconds and when it
ends (SIGTERM, SIGINT, or with `--stdin` its stdin closing):

    {"commands": n, "rejected": n, "states": n, "positions": [...], "first": [...]}
"""

import argparse
import json
import signal
import struct
import sys
import threading
import time

from rosbags.typesys import Stores, get_typestore

from ros2_graph import dds_name, listening_peer

COMMANDS_TYPE = "std_msgs/msg/Float64MultiArray"
STATE_TYPE = "sensor_msgs/msg/JointState"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--listen", required=True, help="Zenoh endpoint, e.g. tcp/127.0.0.1:7447")
    ap.add_argument("--controller", default="/forward_position_controller")
    ap.add_argument("--joints", required=True, help="NAME=START,... in the controller's order, rad")
    ap.add_argument("--domain", type=int, default=0)
    ap.add_argument("--rate", type=float, default=100.0, help="joint states a second")
    ap.add_argument("--report", type=float, default=0.2, help="seconds between two JSON lines")
    ap.add_argument("--stdin", action="store_true", help="end when stdin closes (for a parent process)")
    args = ap.parse_args()

    names, positions = [], []
    for item in args.joints.split(","):
        name, start = item.split("=")
        names.append(name)
        positions.append(float(start))
    store = get_typestore(Stores.ROS2_JAZZY)
    JointState, Header, Time = (store.types[t] for t in (STATE_TYPE, "std_msgs/msg/Header",
                                                          "builtin_interfaces/msg/Time"))
    numpy = __import__("numpy")

    session = listening_peer(args.listen)
    zid = str(session.info.zid())

    def key(topic, msgtype):
        return f"{args.domain}/{topic.strip('/')}/{dds_name(msgtype)}/{store.hash_rihs01(msgtype)}"

    def token(nid, entity, kind, node, topic=None, msgtype=None):
        parts = ["@ros2_lv", str(args.domain), zid, str(nid), str(entity), kind, "%", "%", node]
        if topic is not None:
            parts += [topic.replace("/", "%"), dds_name(msgtype), store.hash_rihs01(msgtype), "::,10:,:,:,,"]
        return "/".join(parts)

    controller = args.controller.rsplit("/", 1)[-1]
    commands_topic = f"{args.controller}/commands"
    tokens = [session.liveliness().declare_token(t) for t in (
        token(0, 0, "NN", controller),
        token(0, 10, "MS", controller, commands_topic, COMMANDS_TYPE),
        token(1, 1, "NN", "joint_state_broadcaster"),
        token(1, 11, "MP", "joint_state_broadcaster", "/joint_states", STATE_TYPE),
    )]

    lock = threading.Lock()
    counts = {"commands": 0, "rejected": 0, "states": 0}
    first = []

    def on_command(sample):
        try:
            msg = store.deserialize_cdr(bytes(sample.payload.to_bytes()), COMMANDS_TYPE)
        except Exception:
            with lock:
                counts["rejected"] += 1
            return
        with lock:
            if len(msg.data) != len(names):
                counts["rejected"] += 1
                return
            positions[:] = [float(v) for v in msg.data]
            counts["commands"] += 1
            if not first:
                first.extend(positions)

    subscriber = session.declare_subscriber(key(commands_topic, COMMANDS_TYPE), on_command)
    publisher = session.declare_publisher(key("/joint_states", STATE_TYPE))
    gid = bytes(range(16, 32))

    done = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: done.set())
    signal.signal(signal.SIGINT, lambda *_: done.set())
    if args.stdin:
        threading.Thread(target=lambda: (sys.stdin.read(), done.set()), daemon=True).start()

    def report():
        with lock:
            line = dict(counts, positions=list(positions), first=list(first))
        print(json.dumps(line), flush=True)

    period, next_state, next_report = 1.0 / args.rate, time.monotonic(), time.monotonic()
    while not done.is_set():
        now_ns = time.time_ns()
        with lock:
            here = numpy.array(positions, dtype=numpy.float64)
            counts["states"] += 1
            seq = counts["states"]
        msg = JointState(
            header=Header(stamp=Time(sec=now_ns // 10**9, nanosec=now_ns % 10**9), frame_id=""),
            name=list(names), position=here, velocity=numpy.array([], dtype=numpy.float64),
            effort=numpy.array([], dtype=numpy.float64))
        attachment = struct.pack("<qq", seq, now_ns) + bytes([len(gid)]) + gid
        publisher.put(bytes(store.serialize_cdr(msg, STATE_TYPE)), attachment=attachment)
        if time.monotonic() >= next_report:
            report()
            next_report += args.report
        next_state += period
        done.wait(max(0.0, next_state - time.monotonic()))
    report()
    subscriber.undeclare()
    publisher.undeclare()
    for t in tokens:
        t.undeclare()
    session.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
