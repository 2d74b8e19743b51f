"""The Nao's side of acrl, on the official NAOqi binding (``qi``): the bridge through which the
arm process moves a joint of a real or simulated Nao, and a simulated Nao that speaks the
protocol a Nao speaks (a libqi session serving an ``ALMotion`` service).

    python -m acrl_node.nao bridge --url tcp://nao.local:9559 --joint LElbowRoll
    python -m acrl_node.nao sim --url tcp://127.0.0.1:9559 [--log calls.jsonl]

The bridge reads one command a line on stdin and answers one line on stdout:
``sense`` -> ``angle A`` (the sensed joint angle, rad), ``set A`` -> ``ok`` (a non-blocking
``setAngles``), ``close`` -> ``closed`` (stiffness off; the bridge exits). It turns the
stiffness on when it starts and says ``ready A``; it says ``error MESSAGE`` and exits with 1
when NAOqi cannot be reached or stops answering, and turns the stiffness off if stdin closes."""

import argparse
import json
import signal
import sys
import threading
import time

import qi

# libqi logs to standard output, which carries the bridge's replies: only this module speaks.
qi.logging.setLevel(qi.logging.SILENT)

#: How fast the simulated joint moves at fractionMaxSpeed 1, rad/s (a Nao elbow's order).
SIM_MAX_SPEED = 7.0
#: The simulated joint's range: the Nao's left elbow roll, rad.
SIM_LIMITS = (-1.5446, -0.0349)


def _say(line: str) -> None:
    sys.stdout.write(line + "\n")
    sys.stdout.flush()


def bridge(url: str, joint: str, speed: float, stiffness: float) -> int:
    session = qi.Session()
    try:
        session.connect(url)
        motion = session.service("ALMotion")
        motion.setStiffnesses(joint, stiffness)
        _say(f"ready {motion.getAngles(joint, True)[0]!r}")
    except RuntimeError as e:
        _say(f"error cannot reach NAOqi at {url}: {e}")
        return 1
    closed = False
    try:
        for line in sys.stdin:
            command, _, arg = line.strip().partition(" ")
            if command == "sense":
                _say(f"angle {motion.getAngles(joint, True)[0]!r}")
            elif command == "set":
                motion.setAngles(joint, float(arg), speed)
                _say("ok")
            elif command == "close":
                motion.setStiffnesses(joint, 0.0)
                closed = True
                _say("closed")
                return 0
            else:
                _say(f"error unknown command {command!r}")
    except RuntimeError as e:
        _say(f"error NAOqi at {url}: {e}")
        return 1
    finally:
        if not closed:
            try:
                motion.setStiffnesses(joint, 0.0)
            except RuntimeError:
                pass
    return 0


class SimulatedMotion:
    """An ``ALMotion`` with one joint that moves toward the commanded angle at a bounded speed
    while it is stiff, as a Nao's does; every call is logged (JSON lines) for the tests."""

    def __init__(self, log):
        self._lock = threading.Lock()
        self._angle = -0.5
        self._target = self._angle
        self._speed = 0.0
        self._stiffness = 0.0
        self._at = time.monotonic()
        self._log = log

    def _note(self, method, *args):
        if self._log:
            self._log.write(json.dumps({"t": time.monotonic(), "method": method, "args": list(args)}) + "\n")
            self._log.flush()

    def _advance(self):
        now = time.monotonic()
        if self._stiffness > 0.0:
            step = self._speed * SIM_MAX_SPEED * (now - self._at)
            gap = self._target - self._angle
            self._angle += max(-step, min(step, gap))
        self._at = now

    def setStiffnesses(self, names, stiffnesses):
        with self._lock:
            self._advance()
            self._stiffness = float(stiffnesses[0] if isinstance(stiffnesses, list) else stiffnesses)
            self._note("setStiffnesses", names, self._stiffness)

    def getAngles(self, names, use_sensors):
        with self._lock:
            self._advance()
            return [self._angle]

    def setAngles(self, names, angles, fraction_max_speed):
        with self._lock:
            self._advance()
            angle = float(angles[0] if isinstance(angles, list) else angles)
            self._target = max(SIM_LIMITS[0], min(SIM_LIMITS[1], angle))
            self._speed = max(0.0, min(1.0, float(fraction_max_speed)))
            self._note("setAngles", names, angle, self._speed)


def sim(url: str, log_path) -> int:
    log = open(log_path, "a") if log_path else None
    session = qi.Session()
    session.listenStandalone(url)
    session.registerService("ALMotion", SimulatedMotion(log))
    stopped = []
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, lambda number, _: stopped.append(number))
    _say(f"ready {url}")
    while not stopped:
        signal.pause()
    session.close()
    return 0


def main() -> int:
    p = argparse.ArgumentParser(prog="python -m acrl_node.nao", description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="what", required=True)
    b = sub.add_parser("bridge", help="move a Nao's joint for the arm process (stdin/stdout)")
    b.add_argument("--url", required=True)
    b.add_argument("--joint", default="LElbowRoll")
    b.add_argument("--speed", type=float, default=0.2)
    b.add_argument("--stiffness", type=float, default=1.0)
    s = sub.add_parser("sim", help="serve a simulated Nao's ALMotion")
    s.add_argument("--url", default="tcp://127.0.0.1:9559")
    s.add_argument("--log", help="append every ALMotion call to this file (JSON lines)")
    a = p.parse_args()
    if a.what == "bridge":
        return bridge(a.url, a.joint, a.speed, a.stiffness)
    return sim(a.url, a.log)


if __name__ == "__main__":
    sys.exit(main())
