"""The facts of the node contract that a process needs before it opens anything: the names of a
run's nodes and services, the settings every process opens the services with, the environment
the supervisor starts a node in, and the clock. ``docs/nodes.md`` explains each."""

import os
import time

#: The environment a node is started in (``acrl run --reward exec:...`` sets them).
RUN_VAR = "ACRL_RUN"
ROLE_VAR = "ACRL_ROLE"
GENERATION_VAR = "ACRL_GENERATION"
#: iceoryx2's root folder and file prefix of the run's domain, if it has its own.
ROOT_VAR = "ACRL_IPC_ROOT"
PREFIX_VAR = "ACRL_IPC_PREFIX"

#: Role codes, as in RoleStatus.role.
ROLES = {"emg": 0, "features": 1, "reward": 2, "learner": 3, "arm": 4, "feedback": 5, "record": 6}
#: Human feedback sources, as in Sources.human_source and the configuration's run.human.
HUMAN_SOURCES = {"teacher": 0, "keyboard": 1, "none": 2}

#: The settings of every service (``acrl layouts`` prints the Rust build's; the tests compare).
HISTORY = 4096
#: The history a node's subscriber asks for (a restarted recorder asks for all of HISTORY).
LOOP_HISTORY = 64
HISTORY_LATEST_ONLY = 1
SUBSCRIBER_MAX_BUFFER_SIZE = 4096
MAX_PUBLISHERS = 32
MAX_SUBSCRIBERS = 16
MAX_NODES = 32
MAX_EVENT_PORTS = 32
EVENT_ID_MAX_VALUE = 1
#: Topics that overwrite their oldest sample instead of waiting for a slow subscriber.
LOSSY = ("status", "info", "sources", "recorded")
#: Topics of which a late subscriber gets the newest sample only.
LATEST_ONLY = ("info", "sources", "recorded")
#: A subscriber's buffer on the loop.
LOOP_BUFFER = 256


def service_name(run: str, topic: str) -> str:
    """Every service of a run lives under ``acrl/<run>/``."""
    return f"acrl/{run}/{topic}"


def node_name(run: str, role: str) -> str:
    return f"acrl/{run}/{role}"


def now_ns() -> int:
    """CLOCK_MONOTONIC in ns, the clock every header is stamped with."""
    return time.clock_gettime_ns(time.CLOCK_MONOTONIC)


def from_environment(name: str, default=None) -> str:
    value = os.environ.get(name, default)
    if value is None:
        raise SystemExit(
            f"acrl_node: {name} is not set: start this program through acrl "
            f"(acrl run --reward exec:'...') or set {RUN_VAR}, {ROLE_VAR} and {GENERATION_VAR}"
        )
    return value
