"""The floor of a hop on Zenoh: a bare publisher and subscriber in two processes on loopback,
at the loop's rate and with a joint state's size, for comparison with the bridge's hop
(`ros2_peer.py` reports sensing to arrival). Prints one JSON object with the hop's quantiles,
in microseconds: {"n": N, "p50_us": ..., "p99_us": ..., "max_us": ...}.

    python zenoh_floor.py [--port 17448] [--count 1500] [--rate 33]
"""

import argparse
import json
import multiprocessing
import struct
import time

import zenoh

KEY = "acrl/floor"


def session(listen=None, connect=None):
    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("listen/endpoints", json.dumps([listen] if listen else []))
    conf.insert_json5("connect/endpoints", json.dumps([connect] if connect else []))
    conf.insert_json5("scouting/multicast/enabled", "false")
    return zenoh.open(conf)


def publish(endpoint, count, rate, ready):
    s = session(listen=endpoint)
    pub = s.declare_publisher(KEY, congestion_control=zenoh.CongestionControl.DROP)
    ready.wait()
    payload = bytearray(120)  # about a one-joint JointState in CDR
    for _ in range(count + 50):
        struct.pack_into("<q", payload, 0, time.time_ns())
        pub.put(bytes(payload))
        time.sleep(1.0 / rate)
    s.close()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--port", type=int, default=17448)
    ap.add_argument("--count", type=int, default=1500)
    ap.add_argument("--rate", type=float, default=33.0)
    args = ap.parse_args()
    endpoint = f"tcp/127.0.0.1:{args.port}"
    ready = multiprocessing.Event()
    p = multiprocessing.Process(target=publish, args=(endpoint, args.count, args.rate, ready))
    p.start()
    time.sleep(1.0)
    s = session(connect=endpoint)
    hops = []

    def on(sample):
        now = time.time_ns()
        (sent,) = struct.unpack_from("<q", bytes(sample.payload.to_bytes()), 0)
        hops.append((now - sent) / 1e3)

    sub = s.declare_subscriber(KEY, on)
    time.sleep(0.5)
    ready.set()
    p.join()
    sub.undeclare()
    s.close()
    d = sorted(hops[: args.count])
    print(json.dumps({"n": len(d), "p50_us": d[len(d) // 2], "p99_us": d[int(len(d) * 0.99)], "max_us": d[-1]}))


if __name__ == "__main__":
    main()
