"""A ROS 2 teacher on Zenoh written apart from acrl's bridge, for the tests of
`bridge.feedback`: it does what a ROS 2 node with rmw_zenoh does to publish on a topic, with
the Python `eclipse-zenoh` package and rosbags' CDR encoder standing for ROS 2.

It connects to the bridge's endpoint, waits until the ROS 2 graph (`@ros2_lv/<domain>/**`)
shows a subscription to `/feedback`, takes the type and type hash from its token, and publishes
on rmw_zenoh's key expression for them, each sample with rmw_zenoh's attachment (sequence
number, source time, a 16-byte id). Besides the presses it sends what a bridge must drop: a
duplicate, a sample too short to be a Float64, a NaN, an old press and one of another type
hash. It prints one JSON object:

    {"token": TOKEN, "key": KEY, "sent": {"press": n, "duplicate": n, "malformed": n,
     "old": n, "refused": n}, "values": [...]}
"""

import argparse
import json
import struct
import sys
import time

from rosbags.typesys import Stores, get_typestore

from ros2_graph import find_entity, open_peer, topic_of


def attachment(seq, source_ns, gid):
    """rmw_zenoh's attachment: int64 sequence number, int64 source time, the id's length, the id."""
    return struct.pack("<qq", seq, source_ns) + bytes([len(gid)]) + gid


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--connect", required=True)
    ap.add_argument("--domain", type=int, default=0)
    ap.add_argument("--presses", type=int, default=4)
    ap.add_argument("--every", type=float, default=0.2, help="seconds between two presses")
    ap.add_argument("--timeout", type=float, default=20.0)
    args = ap.parse_args()

    session = open_peer(args.connect)
    out = {"token": None, "key": None, "sent": {k: 0 for k in ("press", "duplicate", "malformed", "old", "refused")},
           "values": []}
    token, _ = find_entity(session, args.domain, "MS", "/feedback", args.timeout)
    out["token"] = token
    if token is None:
        print(json.dumps(out))
        return 1
    key, msgtype = topic_of(token, args.domain, "/feedback")
    out["key"] = key
    store = get_typestore(Stores.ROS2_JAZZY)
    Float64 = store.types[msgtype]
    type_dds = key.split("/")[2]

    def cdr(value):
        return bytes(store.serialize_cdr(Float64(data=value), Float64.__msgtype__))

    gid = bytes(range(16))
    publisher = session.declare_publisher(key)
    other = session.declare_publisher(f"{args.domain}/feedback/{type_dds}/RIHS01_{'0' * 64}")
    seq = 0

    def put(pub, payload, s, source_ns=None, what="press"):
        pub.put(payload, attachment=attachment(s, source_ns or time.time_ns(), gid))
        out["sent"][what] += 1

    for i in range(args.presses):
        seq += 1
        value = 1.0 if i % 2 == 0 else -0.5
        put(publisher, cdr(value), seq)
        out["values"].append(value)
        time.sleep(args.every)
        if i == 0:
            # What the bridge must drop, between the first and the second press.
            put(publisher, cdr(value), seq, what="duplicate")
            seq += 1
            put(publisher, cdr(1.0)[:9], seq, what="malformed")
            seq += 1
            put(publisher, cdr(float("nan")), seq, what="malformed")
            seq += 1
            put(publisher, cdr(1.0), seq, source_ns=time.time_ns() - 60 * 10**9, what="old")
            seq += 1
            put(other, cdr(1.0), seq, what="refused")
            time.sleep(args.every)
    publisher.undeclare()
    other.undeclare()
    session.close()
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
