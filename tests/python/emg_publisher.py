"""An EMG acquisition process on another host, written apart from acrl, for `acrl run --emg
zenoh:TOPIC`: it publishes raw samples of 8 channels as `std_msgs/msg/Float64MultiArray` on a
ROS 2 topic in rmw_zenoh's conventions (key expression with rosbags' type hash, rmw_zenoh's
attachment, the publisher announced by liveliness tokens), with the Python `eclipse-zenoh`
package and rosbags' CDR standing for ROS 2.

Every `1 / --rate * --batch` seconds one message carries `--batch` samples in order, 8 numbers
each; sample n's channel c is `c + (n % 1000) / 1000`, so a reader can tell which it got. It
listens on `--listen`, and ends on SIGTERM, SIGINT or (with `--stdin`) its stdin closing,
printing {"sent": samples, "messages": messages}."""

import argparse
import json
import signal
import struct
import sys
import threading
import time

import numpy
from rosbags.typesys import Stores, get_typestore

from ros2_graph import dds_name, listening_peer

MSGTYPE = "std_msgs/msg/Float64MultiArray"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--listen", required=True, help="Zenoh endpoint, e.g. tcp/127.0.0.1:7447")
    ap.add_argument("--topic", default="/emg")
    ap.add_argument("--domain", type=int, default=0)
    ap.add_argument("--rate", type=float, default=200.0, help="samples a second")
    ap.add_argument("--batch", type=int, default=4, help="samples a message")
    ap.add_argument("--stdin", action="store_true", help="end when stdin closes (for a parent process)")
    args = ap.parse_args()

    store = get_typestore(Stores.ROS2_JAZZY)
    Array, Layout = store.types[MSGTYPE], store.types["std_msgs/msg/MultiArrayLayout"]
    type_hash = store.hash_rihs01(MSGTYPE)
    dds = dds_name(MSGTYPE)
    session = listening_peer(args.listen)
    zid = str(session.info.zid())
    topic = args.topic.strip("/")
    mangled = args.topic.replace("/", "%")
    tokens = [session.liveliness().declare_token(t) for t in (
        f"@ros2_lv/{args.domain}/{zid}/0/0/NN/%/%/emg_acquisition",
        f"@ros2_lv/{args.domain}/{zid}/0/1/MP/%/%/emg_acquisition/{mangled}/{dds}/{type_hash}/::,10:,:,:,,",
    )]
    publisher = session.declare_publisher(f"{args.domain}/{topic}/{dds}/{type_hash}")
    gid = bytes(range(32, 48))

    done = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: done.set())
    signal.signal(signal.SIGINT, lambda *_: done.set())
    if args.stdin:
        threading.Thread(target=lambda: (sys.stdin.read(), done.set()), daemon=True).start()

    sent, messages = 0, 0
    period = args.batch / args.rate
    next_at = time.monotonic()
    while not done.is_set():
        data = [c + ((sent + i) % 1000) / 1000 for i in range(args.batch) for c in range(8)]
        msg = Array(layout=Layout(dim=[], data_offset=0), data=numpy.array(data, dtype=numpy.float64))
        messages += 1
        attachment = struct.pack("<qq", messages, time.time_ns()) + bytes([len(gid)]) + gid
        publisher.put(bytes(store.serialize_cdr(msg, MSGTYPE)), attachment=attachment)
        sent += args.batch
        next_at += period
        done.wait(max(0.0, next_at - time.monotonic()))
    publisher.undeclare()
    for t in tokens:
        t.undeclare()
    session.close()
    print(json.dumps({"sent": sent, "messages": messages}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
