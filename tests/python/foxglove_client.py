"""A minimal client of the Foxglove WebSocket protocol, written from the protocol's published
specification, for the tests of `acrl run --live`. It offers both names of version 1 of the
protocol: `foxglove.sdk.v1`, which the Foxglove SDK's server (and so acrl) speaks, and the
older `foxglove.websocket.v1`, which earlier servers speak.

It connects (retrying until the server is up), reads the server's channel advertisements,
subscribes to the topics asked for, decodes every message it receives with the schema the
server advertised (mcap-ros2-support's CDR decoder for `ros2msg` schemas) and prints one JSON
object when it has `--count` messages of every topic, or when the server goes away:

    {"server": NAME, "channels": {topic: schema}, "received": {topic: n},
     "samples": {topic: [first decoded messages as dicts]}}
"""

import argparse
import asyncio
import json
import struct
import sys
import time

import websockets
from mcap_ros2._dynamic import generate_dynamic

SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]
MESSAGE_DATA = 0x01  # binary opcode of a message on a subscription
KEEP = 5  # decoded samples printed per topic


def as_dict(msg):
    """A decoded message (nested objects with __slots__) as plain JSON-able values."""
    if isinstance(msg, (list, tuple)):
        return [as_dict(m) for m in msg]
    if hasattr(msg, "__slots__"):
        return {k: as_dict(getattr(msg, k)) for k in msg.__slots__}
    return msg


async def connect(url, timeout_s):
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            return await websockets.connect(url, subprotocols=SUBPROTOCOLS, max_size=None)
        except OSError:
            if time.monotonic() > deadline:
                raise
            await asyncio.sleep(0.05)


async def watch(url, topics, count, timeout_s):
    ws = await connect(url, timeout_s)
    if ws.subprotocol not in SUBPROTOCOLS:
        sys.exit(f"{url}: the server did not accept any of {SUBPROTOCOLS} (got {ws.subprotocol})")
    server, channels, decoders, subscribed = None, {}, {}, {}
    received = {t: 0 for t in topics}
    samples = {t: [] for t in topics}
    deadline = time.monotonic() + timeout_s
    try:
        while min(received.values()) < count and time.monotonic() < deadline:
            try:
                frame = await asyncio.wait_for(ws.recv(), timeout=max(0.0, deadline - time.monotonic()))
            except (asyncio.TimeoutError, websockets.ConnectionClosed):
                break
            if isinstance(frame, str):
                op = json.loads(frame)
                if op["op"] == "serverInfo":
                    server = op["name"]
                elif op["op"] == "advertise":
                    wanted = []
                    for ch in op["channels"]:
                        channels[ch["topic"]] = ch["schemaName"]
                        if ch["topic"] in topics and ch["topic"] not in subscribed.values():
                            if ch["encoding"] != "cdr" or ch["schemaEncoding"] != "ros2msg":
                                sys.exit(f"{ch['topic']}: {ch['encoding']}/{ch['schemaEncoding']}, not cdr/ros2msg")
                            sub = len(subscribed) + 1
                            subscribed[sub] = ch["topic"]
                            decoders[sub] = generate_dynamic(ch["schemaName"], ch["schema"])[ch["schemaName"]]
                            wanted.append({"id": sub, "channelId": ch["id"]})
                    if wanted:
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": wanted}))
                continue
            if frame[0] != MESSAGE_DATA:
                continue
            sub, _stamp = struct.unpack_from("<IQ", frame, 1)
            topic = subscribed[sub]
            received[topic] += 1
            if len(samples[topic]) < KEEP:
                samples[topic].append(as_dict(decoders[sub](frame[13:])))
    finally:
        await ws.close()
    print(json.dumps({"subprotocol": ws.subprotocol, "server": server, "channels": channels, "received": received, "samples": samples}))


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--url", required=True, help="ws://HOST:PORT of the live view")
    p.add_argument("--topic", action="append", required=True, help="a topic to subscribe to (repeatable)")
    p.add_argument("--count", type=int, default=50, help="stop after this many messages of every topic")
    p.add_argument("--timeout", type=float, default=60.0, help="give up after this many seconds")
    a = p.parse_args()
    asyncio.run(watch(a.url, a.topic, a.count, a.timeout))


if __name__ == "__main__":
    main()
