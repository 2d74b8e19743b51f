"""The payloads of a run's services as ctypes structures, byte for byte as the Rust build lays
them out (``shared/src/messages.rs``) and under the same iceoryx2 type names, so that a Python
process opens the same services. ``acrl layouts`` prints the Rust side; the tests compare the
two (``python -m acrl_node.layouts``)."""

import ctypes

c_u32, c_u64, c_f64, c_u8 = ctypes.c_uint32, ctypes.c_uint64, ctypes.c_double, ctypes.c_uint8

#: The most features a Features sample carries (the tile coder's limit).
MAX_ACTIVE = 32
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


@_payload("acrl::JointState.v2")
class JointState(ctypes.Structure):
    """The arm's state at the start of tick ``header.seq``: the sensed angle and the target."""

    _fields_ = [
        ("header", Header),
        ("theta", c_f64),
        ("target", c_f64),
        ("misses", c_u32),
        ("reserved", c_u32),
    ]


@_payload("acrl::EmgSample.v2")
class EmgSample(ctypes.Structure):
    _fields_ = [
        ("header", Header),
        ("tick", c_u64),
        ("raw", c_f64 * CHANNELS),
        ("s_emg", c_f64),
        ("closes_tick", c_u32),
        ("reserved", c_u32),
    ]


@_payload("acrl::Features.v2")
class Features(ctypes.Structure):
    _fields_ = [
        ("header", Header),
        ("theta", c_f64),
        ("s_emg", c_f64),
        ("u_theta", c_f64),
        ("u_emg", c_f64),
        ("active", c_u32 * MAX_ACTIVE),
        ("n_active", c_u32),
        ("emg_age", c_u32),
    ]


@_payload("acrl::Reward.v2")
class Reward(ctypes.Structure):
    """The reward of tick ``header.seq``: ``total`` is what the learner receives."""

    #: ``source`` of a reward from a process not built into acrl (an ``exec:`` source).
    EXTERNAL_SOURCE = 100
    _fields_ = [
        ("header", Header),
        ("total", c_f64),
        ("env", c_f64),
        ("human", c_f64),
        ("presses", c_u32),
        ("source", c_u32),
        ("generation", c_u32),
        ("reserved", c_u32),
    ]


@_payload("acrl::Action.v3")
class Action(ctypes.Structure):
    _fields_ = [
        ("header", Header),
        ("a", c_f64),
        ("mu", c_f64),
        ("sigma", c_f64),
        ("delta", c_f64),
        ("h", c_f64),
        ("h_known", c_f64),
        ("update", c_u32),
        ("hold", c_u32),
        ("reward_source", c_u32),
        ("reward_generation", c_u32),
    ]


@_payload("acrl::HumanFeedback.v2")
class HumanFeedback(ctypes.Structure):
    """A key press (``kind`` PRESS, value ``r_h``, due on ``due_tick``) or the mark that every
    press due at or before ``due_tick`` has been sent (``kind`` CLOSED)."""

    PRESS = 0
    CLOSED = 1
    TEACHER = 0
    KEYBOARD = 1
    #: ``due_tick`` of a live press: the first tick after it arrives.
    NEXT_TICK = 2**64 - 1
    _fields_ = [
        ("header", Header),
        ("due_tick", c_u64),
        ("value", c_f64),
        ("kind", c_u32),
        ("source", c_u32),
        ("generation", c_u32),
        ("reserved", c_u32),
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
