"""The payloads of a run's services as ctypes structures, byte for byte as the Rust build lays
them out (``shared/src/messages.rs``) and under the same iceoryx2 type names, so that a Python
process opens the same services. ``acrl layouts`` prints the Rust side; the tests compare the
two (``python -m acrl_node.layouts``)."""

import ctypes

c_u32, c_u64, c_f64, c_u8 = ctypes.c_uint32, ctypes.c_uint64, ctypes.c_double, ctypes.c_uint8

#: The most features a block of a Features sample carries (the tile coder's limit).
MAX_ACTIVE = 32
#: The most joints a sample carries; its ``joints`` says how many of the slots are in use.
MAX_JOINTS = 8
#: ``HumanFeedback.joint`` of a press for every joint.
ALL_JOINTS = 2**32 - 1
#: EMG channels.
CHANNELS = 8
#: The length of the run folder path in RunInfo.
RUN_DIR_LEN = 512


class Header(ctypes.Structure):
    """What every sample starts with: seq, the tick's origin time, the publish time
    (CLOCK_MONOTONIC, ns) and the flags."""

    END = 1
    WARMUP = 2
    _fields_ = [
        ("seq", c_u64),
        ("t_origin_ns", c_u64),
        ("t_pub_ns", c_u64),
        ("flags", c_u32),
        ("reserved", c_u32),
    ]

    def is_end(self) -> bool:
        return bool(self.flags & Header.END)

    def is_warmup(self) -> bool:
        return bool(self.flags & Header.WARMUP)


def _payload(name: str):
    """Gives a structure the iceoryx2 type name of its Rust twin."""

    def named(cls):
        cls.type_name = staticmethod(lambda: name)
        return cls

    return named


JOINTS = c_f64 * MAX_JOINTS


@_payload("acrl::JointState.v3")
class JointState(ctypes.Structure):
    """The arm's state at the start of tick ``header.seq``: each joint's sensed angle, target
    and velocity, ``theta[j]`` for ``j < joints``."""

    _fields_ = [
        ("header", Header),
        ("theta", JOINTS),
        ("target", JOINTS),
        ("velocity", JOINTS),
        ("misses", c_u32),
        ("joints", c_u32),
    ]


@_payload("acrl::EmgSample.v3")
class EmgSample(ctypes.Structure):
    _fields_ = [
        ("header", Header),
        ("tick", c_u64),
        ("raw", c_f64 * CHANNELS),
        ("s_emg", JOINTS),
        ("closes_tick", c_u32),
        ("joints", c_u32),
    ]


@_payload("acrl::Features.v3")
class Features(ctypes.Structure):
    _fields_ = [
        ("header", Header),
        ("theta", JOINTS),
        ("s_emg", JOINTS),
        ("u_theta", JOINTS),
        ("u_emg", JOINTS),
        ("active", (c_u32 * MAX_ACTIVE) * MAX_JOINTS),
        ("n_active", c_u32 * MAX_JOINTS),
        ("joints", c_u32),
        ("blocks", c_u32),
        ("emg_age", c_u32),
        ("reserved", c_u32),
    ]


@_payload("acrl::Reward.v3")
class Reward(ctypes.Structure):
    """The reward of tick ``header.seq``, per joint: ``total[j]`` is what joint ``j``'s learner
    receives (with ``reward.scope = "arm"`` every joint takes their mean)."""

    #: ``source`` of a reward from a process not built into acrl (an ``exec:`` source).
    EXTERNAL_SOURCE = 100
    _fields_ = [
        ("header", Header),
        ("total", JOINTS),
        ("env", JOINTS),
        ("human", JOINTS),
        ("presses", c_u32),
        ("source", c_u32),
        ("generation", c_u32),
        ("joints", c_u32),
    ]


@_payload("acrl::Action.v4")
class Action(ctypes.Structure):
    _fields_ = [
        ("header", Header),
        ("a", JOINTS),
        ("mu", JOINTS),
        ("sigma", JOINTS),
        ("delta", JOINTS),
        ("h", JOINTS),
        ("h_known", JOINTS),
        ("update", c_u32),
        ("hold", c_u32),
        ("reward_source", c_u32),
        ("reward_generation", c_u32),
        ("joints", c_u32),
        ("critics", c_u32),
    ]


@_payload("acrl::HumanFeedback.v3")
class HumanFeedback(ctypes.Structure):
    """A key press (``kind`` PRESS, value ``r_h``, due on ``due_tick``) or the mark that every
    press due at or before ``due_tick`` has been sent (``kind`` CLOSED)."""

    PRESS = 0
    CLOSED = 1
    TEACHER = 0
    KEYBOARD = 1
    REMOTE = 2
    #: ``due_tick`` of a live press: the first tick after it arrives.
    NEXT_TICK = 2**64 - 1
    _fields_ = [
        ("header", Header),
        ("due_tick", c_u64),
        ("value", c_f64),
        ("kind", c_u32),
        ("source", c_u32),
        ("generation", c_u32),
        ("joint", c_u32),
    ]


@_payload("acrl::Sources.v2")
class Sources(ctypes.Structure):
    _fields_ = [
        ("header", Header),
        ("reward_source", c_u32),
        ("reward_generation", c_u32),
        ("human_source", c_u32),
        ("feedback_generation", c_u32),
    ]


@_payload("acrl::RoleStatus.v2")
class RoleStatus(ctypes.Structure):
    READY = 0
    RUNNING = 1
    FINISHED = 2
    FAILED = 3
    _fields_ = [
        ("header", Header),
        ("tick", c_u64),
        ("role", c_u32),
        ("pid", c_u32),
        ("state", c_u32),
        ("generation", c_u32),
    ]


@_payload("acrl::Recorded.v1")
class Recorded(ctypes.Structure):
    """How far the run's recording is on the disk (the arm's concern; no node sends it)."""

    _fields_ = [("header", Header)]


@_payload("acrl::RunInfo.v2")
class RunInfo(ctypes.Structure):
    _fields_ = [
        ("header", Header),
        ("supervisor_pid", c_u32),
        ("dir_len", c_u32),
        ("dir", c_u8 * RUN_DIR_LEN),
    ]

    def run_dir(self) -> str:
        return bytes(self.dir[: self.dir_len]).decode("utf-8")


#: Every payload, by its Rust name.
PAYLOADS = {
    c.__name__: c
    for c in (
        Header,
        JointState,
        EmgSample,
        Features,
        Reward,
        Action,
        HumanFeedback,
        Sources,
        RoleStatus,
        RunInfo,
        Recorded,
    )
}
