"""A reward source on ROS 2, written apart from acrl, for `acrl run --reward ros2:NAMESPACE`:
the paper's relative reward (Section 4: `--on-target` within `--threshold` of the target,
otherwise minus the distance), one per joint, as a ROS 2 node under rmw_zenoh would give it,
with the Python `eclipse-zenoh` package and rosbags' CDR and type hashes standing for ROS 2.
The acrl_msgs types come from the repository's `ros2/acrl_msgs/msg` definitions.

- `NAMESPACE/joint_state` (`acrl_msgs/msg/JointState`): each tick offered.
- `NAMESPACE/reward` (`acrl_msgs/msg/Reward`): its reward, with the tick's `seq`.

It listens on `--listen`, announces its node in the ROS 2 graph, prints `ready` once it
subscribes, and a JSON line when it ends (SIGTERM, SIGINT, its stdin closing, or after
answering `--exit-after` ticks, as a node that crashes):

    {"answered": n, "ticks": [first, last], "warmups": n}
"""

import argparse
import json
import os
import pathlib
import signal
import struct
import sys
import threading

import numpy
from rosbags.typesys import Stores, get_typestore, get_types_from_msg

from ros2_graph import dds_name, listening_peer

STATE_TYPE = "acrl_msgs/msg/JointState"
REWARD_TYPE = "acrl_msgs/msg/Reward"
WARMUP = 2


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--listen", required=True, help="Zenoh endpoint, e.g. tcp/127.0.0.1:7447")
    ap.add_argument("--namespace", default="/acrl_reward")
    ap.add_argument("--domain", type=int, default=0)
    ap.add_argument("--threshold", type=float, default=0.1)
    ap.add_argument("--on-target", type=float, default=1.0)
    ap.add_argument("--exit-after", type=int, default=0, help="end after this many answers (0: never)")
    args = ap.parse_args()

    store = get_typestore(Stores.EMPTY)
    msgs = pathlib.Path(__file__).resolve().parents[2] / "ros2" / "acrl_msgs" / "msg"
    for f in sorted(msgs.glob("*.msg")):
        store.register(get_types_from_msg(f.read_text(), f"acrl_msgs/msg/{f.stem}"))
    Reward = store.types[REWARD_TYPE]

    session = listening_peer(args.listen)
    zid = str(session.info.zid())
    ns = args.namespace.rstrip("/")

    def key(topic, msgtype):
        return f"{args.domain}/{topic.strip('/')}/{dds_name(msgtype)}/{store.hash_rihs01(msgtype)}"

    def token(entity, kind, topic=None, msgtype=None):
        parts = ["@ros2_lv", str(args.domain), zid, "0", str(entity), kind, "%", "%", "relative_reward"]
        if topic is not None:
            parts += [topic.replace("/", "%"), dds_name(msgtype), store.hash_rihs01(msgtype), "::,10:,:,:,,"]
        return "/".join(parts)

    tokens = [session.liveliness().declare_token(t) for t in (
        token(0, "NN"),
        token(1, "MS", f"{ns}/joint_state", STATE_TYPE),
        token(2, "MP", f"{ns}/reward", REWARD_TYPE),
    )]
    publisher = session.declare_publisher(key(f"{ns}/reward", REWARD_TYPE))
    # A publisher's id is new with each process, as rmw_zenoh's are.
    gid = os.urandom(16)
    lock = threading.Lock()
    counts = {"answered": 0, "ticks": [None, None], "warmups": 0, "sent": 0}
    done = threading.Event()

    def on_tick(sample):
        js = store.deserialize_cdr(bytes(sample.payload.to_bytes()), STATE_TYPE)
        if js.flags & WARMUP:
            with lock:
                counts["warmups"] += 1
            return
        total = []
        for j in range(js.joints):
            error = abs(float(js.theta[j]) - float(js.target[j]))
            total.append(args.on_target if error <= args.threshold else -error)
        values = numpy.array(total, dtype=numpy.float64)
        msg = Reward(seq=js.seq, t_origin_ns=js.t_origin_ns, t_pub_ns=0, flags=0, total=values,
                     env=values.copy(), human=numpy.zeros(js.joints), presses=0, source=100,
                     generation=0, joints=js.joints)
        with lock:
            if done.is_set():
                return
            counts["sent"] += 1
            attachment = struct.pack("<qq", counts["sent"], 0) + bytes([len(gid)]) + gid
            publisher.put(bytes(store.serialize_cdr(msg, REWARD_TYPE)), attachment=attachment)
            counts["answered"] += 1
            first, _ = counts["ticks"]
            counts["ticks"] = [js.seq if first is None else first, js.seq]
            if args.exit_after and counts["answered"] >= args.exit_after:
                done.set()

    subscriber = session.declare_subscriber(key(f"{ns}/joint_state", STATE_TYPE), on_tick)
    print("ready", flush=True)
    signal.signal(signal.SIGTERM, lambda *_: done.set())
    signal.signal(signal.SIGINT, lambda *_: done.set())
    threading.Thread(target=lambda: (sys.stdin.read(), done.set()), daemon=True).start()
    done.wait()
    subscriber.undeclare()
    with lock:
        counts.pop("sent")
        print(json.dumps(counts), flush=True)
    publisher.undeclare()
    for t in tokens:
        t.undeclare()
    session.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
