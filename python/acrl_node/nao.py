"""The Nao's side of acrl, on the official NAOqi binding (``qi``): the bridge through which the
arm process moves joints of a real or simulated Nao, and a simulated Nao that speaks the
protocol a Nao speaks (a libqi session serving an ``ALMotion`` service).

    python -m acrl_node.nao bridge --url tcp://nao.local:9559 --joints LShoulderPitch,LElbowRoll
    python -m acrl_node.nao sim --url tcp://127.0.0.1:9559 --joints LElbowRoll:-1.5446:-0.0349:-0.5,...

The bridge reads one command a line on stdin and answers one line on stdout, the angles of the
joints in the order of ``--joints``, separated by spaces: ``sense`` -> ``angles A...`` (one
``getAngles`` of all, rad), ``set A...`` -> ``ok`` (one non-blocking ``setAngles`` of all),
``close`` -> ``closed`` (stiffness off; the bridge exits). It turns the joints' stiffness on
when it starts and says ``ready A...``; it says ``error MESSAGE`` and exits with 1 when NAOqi
cannot be reached or stops answering, and turns the stiffness off if stdin closes.

The simulated Nao serves the joints of ``--joints`` (``NAME:MIN:MAX:START``, NAOqi's ranges and
where each joint stands at power-up, as ``acrl sim-device nao`` passes them from the arm's
table), each moving toward its commanded angle at a bounded speed while it is stiff."""

import argparse
import json
import signal
import sys
import threading
import time

import qi

# libqi logs to standard output, which carries the bridge's replies: only this module speaks.
qi.logging.setLevel(qi.logging.SILENT)

#: How fast a simulated joint moves at fractionMaxSpeed 1, rad/s (a Nao arm joint's order).
SIM_MAX_SPEED = 7.0


def _say(line: str) -> None:
    sys.stdout.write(line + "\n")
    sys.stdout.flush()


def _angles(values) -> str:
    return " ".join(repr(float(v)) for v in values)


def bridge(url: str, joints: list, speed: float, stiffness: float) -> int:
    session = qi.Session()
    try:
        session.connect(url)
        motion = session.service("ALMotion")
        motion.setStiffnesses(joints, stiffness)
        _say(f"ready {_angles(motion.getAngles(joints, True))}")
    except RuntimeError as e:
        _say(f"error cannot reach NAOqi at {url}: {e}")
        return 1
    closed = False
    try:
        for line in sys.stdin:
            command, _, arg = line.strip().partition(" ")
            if command == "sense":
                _say(f"angles {_angles(motion.getAngles(joints, True))}")
            elif command == "set":
                angles = [float(a) for a in arg.split()]
                if len(angles) != len(joints):
                    _say(f"error {len(angles)} angles for {len(joints)} joints")
                    continue
                motion.setAngles(joints, angles, speed)
                _say("ok")
            elif command == "close":
                motion.setStiffnesses(joints, 0.0)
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
                motion.setStiffnesses(joints, 0.0)
            except RuntimeError:
                pass
    return 0


class SimulatedJoint:
    """One joint: where it is, where it is sent, how fast and how stiff."""

    def __init__(self, low: float, high: float, start: float):
        self.range = (low, high)
        self.angle = max(low, min(high, start))
        self.target = self.angle
        self.speed = 0.0
        self.stiffness = 0.0

    def advance(self, dt: float) -> None:
        if self.stiffness > 0.0:
            step = self.speed * SIM_MAX_SPEED * dt
            self.angle += max(-step, min(step, self.target - self.angle))


class SimulatedMotion:
    """An ``ALMotion`` whose joints move toward their commanded angles at a bounded speed while
    they are stiff, as a Nao's do. Like NAOqi it takes one name or a list of names (``LArm``
    for the whole arm), and one value for all of them or one each; every call is logged (JSON
    lines) for the tests."""

    def __init__(self, joints: dict, log):
        self._lock = threading.Lock()
        self._joints = joints
        self._at = time.monotonic()
        self._log = log

    def _note(self, method, *args):
        if self._log:
            self._log.write(json.dumps({"t": time.monotonic(), "method": method, "args": list(args)}) + "\n")
            self._log.flush()

    def _advance(self):
        now = time.monotonic()
        for joint in self._joints.values():
            joint.advance(now - self._at)
        self._at = now

    def _names(self, names) -> list:
        names = [names] if isinstance(names, str) else list(names)
        if names == ["LArm"]:
            return list(self._joints)
        unknown = [n for n in names if n not in self._joints]
        if unknown:
            raise RuntimeError(f"ALMotion: unknown joint {unknown[0]!r} (this Nao has {', '.join(self._joints)})")
        return names

    @staticmethod
    def _each(values, names: list) -> list:
        values = [float(v) for v in values] if isinstance(values, (list, tuple)) else [float(values)] * len(names)
        if len(values) != len(names):
            raise RuntimeError(f"ALMotion: {len(values)} values for {len(names)} joints")
        return values

    def setStiffnesses(self, names, stiffnesses):
        with self._lock:
            self._advance()
            names = self._names(names)
            values = self._each(stiffnesses, names)
            for name, s in zip(names, values):
                self._joints[name].stiffness = max(0.0, min(1.0, s))
            self._note("setStiffnesses", names, values)

    def getAngles(self, names, use_sensors):
        with self._lock:
            self._advance()
            names = self._names(names)
            self._note("getAngles", names, bool(use_sensors))
            return [self._joints[n].angle for n in names]

    def setAngles(self, names, angles, fraction_max_speed):
        with self._lock:
            self._advance()
            names = self._names(names)
            values = self._each(angles, names)
            speed = max(0.0, min(1.0, float(fraction_max_speed)))
            for name, angle in zip(names, values):
                joint = self._joints[name]
                joint.target = max(joint.range[0], min(joint.range[1], angle))
                joint.speed = speed
            self._note("setAngles", names, values, speed)


def _joint_table(text: str) -> dict:
    joints = {}
    for entry in text.split(","):
        name, low, high, start = entry.split(":")
        joints[name] = SimulatedJoint(float(low), float(high), float(start))
    return joints


def sim(url: str, joints: dict, log_path) -> int:
    log = open(log_path, "a") if log_path else None
    session = qi.Session()
    session.listenStandalone(url)
    session.registerService("ALMotion", SimulatedMotion(joints, log))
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
    b = sub.add_parser("bridge", help="move a Nao's joints for the arm process (stdin/stdout)")
    b.add_argument("--url", required=True)
    b.add_argument("--joints", default="LElbowRoll", help="NAOqi's names, separated by commas")
    b.add_argument("--speed", type=float, default=0.2)
    b.add_argument("--stiffness", type=float, default=1.0)
    s = sub.add_parser("sim", help="serve a simulated Nao's ALMotion")
    s.add_argument("--url", default="tcp://127.0.0.1:9559")
    s.add_argument("--joints", required=True, type=_joint_table, help="NAME:MIN:MAX:START of each joint, separated by commas")
    s.add_argument("--log", help="append every ALMotion call to this file (JSON lines)")
    a = p.parse_args()
    if a.what == "bridge":
        return bridge(a.url, a.joints.split(","), a.speed, a.stiffness)
    return sim(a.url, a.joints, a.log)


if __name__ == "__main__":
    sys.exit(main())
