"""A ROS 2 peer on Zenoh written apart from acrl's bridge, for the tests of `acrl run --zenoh`:
it does what a ROS 2 node with rmw_zenoh does to find and read a topic, with the Python
`eclipse-zenoh` package and rosbags' CDR decoder standing for ROS 2 (none is installed here).

It connects to the bridge's endpoint, asks Zenoh's liveliness tokens of the ROS 2 graph
(`@ros2_lv/<domain>/**`) until a publisher of the topic shows, takes the type and type hash
from that token, subscribes to the key expression rmw_zenoh gives that topic and type, decodes
`--count` samples as the type the token names (a JointState or a DiagnosticArray), and prints
one JSON object:

    {"token": TOKEN, "node_tokens": [...], "key": KEY, "received": n,
     "samples": [{"name": [...], "position": [...], "velocity": [...], "stamp_ns": t,
                  "received_ns": t}],       (a DiagnosticArray: "status": [{"name", "level",
                                             "message", "values": {key: value}}])
     "attachments": [{"seq": s, "source_ns": t, "gid_len": 16}]}
"""

import argparse
import json
import struct
import sys
import threading
import time

import zenoh
from rosbags.typesys import Stores, get_typestore


def find_publisher(session, domain, topic, limit):
    """The liveliness token of a publisher of `topic`, and every node token seen."""
    mangled = topic.replace("/", "%")
    until = time.monotonic() + limit
    while time.monotonic() < until:
        tokens = [str(r.ok.key_expr) for r in session.liveliness().get(f"@ros2_lv/{domain}/**", timeout=1.0) if r.ok]
        nodes = [t for t in tokens if t.split("/")[5] == "NN"]
        for t in tokens:
            parts = t.split("/")
            if len(parts) == 13 and parts[5] == "MP" and parts[9] == mangled:
                return t, nodes
        time.sleep(0.1)
    return None, []


def read_attachment(raw):
    """rmw_zenoh's attachment: int64 sequence number, int64 source time, 16-byte id (LEB128 length first)."""
    seq, source_ns = struct.unpack_from("<qq", raw, 0)
    return {"seq": seq, "source_ns": source_ns, "gid_len": raw[16]}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--connect", required=True)
    ap.add_argument("--domain", type=int, default=0)
    ap.add_argument("--topic", default="/joint_states")
    ap.add_argument("--count", type=int, default=20)
    ap.add_argument("--timeout", type=float, default=20.0)
    args = ap.parse_args()

    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("connect/endpoints", json.dumps([args.connect]))
    conf.insert_json5("listen/endpoints", "[]")
    conf.insert_json5("scouting/multicast/enabled", "false")
    session = zenoh.open(conf)

    token, nodes = find_publisher(session, args.domain, args.topic, args.timeout)
    out = {"token": token, "node_tokens": nodes, "key": None, "received": 0, "samples": [], "attachments": []}
    if token is None:
        print(json.dumps(out))
        return 1
    parts = token.split("/")
    type_dds, type_hash = parts[10].replace("%", "/"), parts[11].replace("%", "/")
    key = f"{args.domain}/{args.topic.strip('/')}/{type_dds}/{type_hash}"
    out["key"] = key
    # sensor_msgs::msg::dds_::JointState_ -> sensor_msgs/msg/JointState
    pkg, kind, _, name = type_dds.split("::")
    msgtype = f"{pkg}/{kind}/{name.rstrip('_')}"
    store = get_typestore(Stores.ROS2_JAZZY)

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
            decoded = {
                "stamp_ns": msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec,
                "received_ns": received_ns,
            }
            if msgtype == "diagnostic_msgs/msg/DiagnosticArray":
                decoded["status"] = [
                    {"name": st.name, "level": int(st.level), "message": st.message,
                     "values": {kv.key: kv.value for kv in st.values}}
                    for st in msg.status
                ]
            else:
                decoded["name"] = list(msg.name)
                decoded["position"] = [float(x) for x in msg.position]
                decoded["velocity"] = [float(x) for x in msg.velocity]
            out["samples"].append(decoded)
            if att is not None:
                out["attachments"].append(read_attachment(bytes(att.to_bytes())))
            if out["received"] >= args.count:
                done.set()

    sub = session.declare_subscriber(key, on_sample)
    done.wait(args.timeout)
    sub.undeclare()
    session.close()
    print(json.dumps(out))
    return 0 if out["received"] >= args.count else 1


if __name__ == "__main__":
    sys.exit(main())
