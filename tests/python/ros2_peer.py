"""A ROS 2 peer on Zenoh written apart from acrl's bridge, for the tests of `acrl run --zenoh`:
it does what a ROS 2 node with rmw_zenoh does to find and read a topic, with the Python
`eclipse-zenoh` package and rosbags' CDR decoder standing for ROS 2 (none is installed here).

It connects to the bridge's endpoint, asks Zenoh's liveliness tokens of the ROS 2 graph
(`@ros2_lv/<domain>/**`) until a publisher of the topic shows, takes the type and type hash
from that token, subscribes to the key expression rmw_zenoh gives that topic and type, decodes
`--count` samples as the type the token names (a JointState, a DiagnosticArray, a Log, or one
of acrl's own `acrl_msgs`, registered from the repository's `ros2/acrl_msgs/msg`), says
`subscribed KEY` on its standard error once it is subscribed, and prints one JSON object:

    {"token": TOKEN, "node_tokens": [...], "key": KEY, "received": n,
     "samples": [{"name": [...], "position": [...], "velocity": [...], "stamp_ns": t,
                  "received_ns": t}],       (a DiagnosticArray: "status": [{"name", "level",
                                             "message", "values": {key: value}}]; a Log:
                                             "level", "name", "msg")
                                             an acrl_msgs message: its fields, arrays as lists)
     "attachments": [{"seq": s, "source_ns": t, "gid_len": 16}],
     "hash_ok": whether the token's type hash is rosbags' hash of the type}
"""

import argparse
import dataclasses
import json
import pathlib
import struct
import sys
import threading
import time

from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from ros2_graph import find_entity, open_peer, topic_of


def read_attachment(raw):
    """rmw_zenoh's attachment: int64 sequence number, int64 source time, 16-byte id (LEB128 length first)."""
    seq, source_ns = struct.unpack_from("<qq", raw, 0)
    return {"seq": seq, "source_ns": source_ns, "gid_len": raw[16]}


def stamped(stamp, received_ns):
    """A decoded sample's stamp and arrival, in ns."""
    return {"stamp_ns": stamp.sec * 1_000_000_000 + stamp.nanosec, "received_ns": received_ns}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--connect", required=True)
    ap.add_argument("--domain", type=int, default=0)
    ap.add_argument("--topic", default="/joint_states")
    ap.add_argument("--count", type=int, default=20)
    ap.add_argument("--timeout", type=float, default=20.0)
    ap.add_argument("--root-ca", help="for a tls/ endpoint: the certificate authority's PEM file")
    args = ap.parse_args()

    session = open_peer(args.connect, args.root_ca)
    token, nodes = find_entity(session, args.domain, "MP", args.topic, args.timeout)
    out = {"token": token, "node_tokens": nodes, "key": None, "received": 0, "samples": [], "attachments": []}
    if token is None:
        print(json.dumps(out))
        return 1
    key, msgtype = topic_of(token, args.domain, args.topic)
    out["key"] = key
    store = get_typestore(Stores.ROS2_JAZZY)
    msgs = pathlib.Path(__file__).resolve().parents[2] / "ros2" / "acrl_msgs" / "msg"
    for f in sorted(msgs.glob("*.msg")):
        store.register(get_types_from_msg(f.read_text(), f"acrl_msgs/msg/{f.stem}"))
    out["hash_ok"] = key.rsplit("/", 1)[-1] == store.hash_rihs01(msgtype)

    done = threading.Event()
    lock = threading.Lock()

    def on_sample(sample):
        received_ns = time.time_ns()
        raw = bytes(sample.payload.to_bytes())
        msg = store.deserialize_cdr(raw, msgtype)
        att = sample.attachment
        with lock:
            if out["received"] >= args.count:
                return
            out["received"] += 1
            if msgtype.startswith("acrl_msgs/"):
                decoded = {"received_ns": received_ns}
                for field in dataclasses.fields(msg):
                    if field.name.startswith("__"):  # rosbags' own, such as __msgtype__
                        continue
                    v = getattr(msg, field.name)
                    decoded[field.name] = [float(x) for x in v] if hasattr(v, "__len__") else int(v)
            elif msgtype == "rcl_interfaces/msg/Log":
                decoded = stamped(msg.stamp, received_ns)
                decoded.update(level=int(msg.level), name=msg.name, msg=msg.msg)
            elif msgtype == "diagnostic_msgs/msg/DiagnosticArray":
                decoded = stamped(msg.header.stamp, received_ns)
                decoded["status"] = [
                    {"name": st.name, "level": int(st.level), "message": st.message,
                     "values": {kv.key: kv.value for kv in st.values}}
                    for st in msg.status
                ]
            else:
                decoded = stamped(msg.header.stamp, received_ns)
                decoded["name"] = list(msg.name)
                decoded["position"] = [float(x) for x in msg.position]
                decoded["velocity"] = [float(x) for x in msg.velocity]
            out["samples"].append(decoded)
            if att is not None:
                out["attachments"].append(read_attachment(bytes(att.to_bytes())))
            if out["received"] >= args.count:
                done.set()

    sub = session.declare_subscriber(key, on_sample)
    print(f"subscribed {key}", file=sys.stderr, flush=True)
    done.wait(args.timeout)
    sub.undeclare()
    session.close()
    print(json.dumps(out))
    return 0 if out["received"] >= args.count else 1


if __name__ == "__main__":
    sys.exit(main())
