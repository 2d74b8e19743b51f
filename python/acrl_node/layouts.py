"""Checks this package's payloads against a Rust build's: ``acrl layouts | python -m
acrl_node.layouts`` exits with 1 and names every difference (a type name, a size, a field's
name, offset or size), so the two can never drift apart unnoticed."""

import ctypes
import json
import sys

from . import contract
from .messages import PAYLOADS

#: The service settings of ``acrl layouts`` and this package's names for them.
SETTINGS = {
    "history": contract.HISTORY,
    "loop_history": contract.LOOP_HISTORY,
    "history_latest_only": contract.HISTORY_LATEST_ONLY,
    "subscriber_max_buffer_size": contract.SUBSCRIBER_MAX_BUFFER_SIZE,
    "max_publishers": contract.MAX_PUBLISHERS,
    "max_subscribers": contract.MAX_SUBSCRIBERS,
    "max_nodes": contract.MAX_NODES,
    "max_event_ports": contract.MAX_EVENT_PORTS,
    "event_id_max_value": contract.EVENT_ID_MAX_VALUE,
    "lossy": list(contract.LOSSY),
    "latest_only": list(contract.LATEST_ONLY),
}


def differences(rust: dict) -> list:
    """What differs between the Rust layouts (``acrl layouts``'s JSON) and this package's."""
    found = []
    seen = set()
    for p in rust["payloads"]:
        name = p["name"]
        seen.add(name)
        cls = PAYLOADS.get(name)
        if cls is None:
            found.append(f"{name}: no such structure in acrl_node.messages")
            continue
        if hasattr(cls, "type_name") and cls.type_name() != p["type_name"]:
            found.append(f"{name}: type name {cls.type_name()!r}, Rust {p['type_name']!r}")
        if ctypes.sizeof(cls) != p["size"] or ctypes.alignment(cls) != p["align"]:
            found.append(
                f"{name}: size {ctypes.sizeof(cls)} align {ctypes.alignment(cls)}, "
                f"Rust size {p['size']} align {p['align']}"
            )
        ours = [f[0] for f in cls._fields_]
        theirs = [f["name"] for f in p["fields"]]
        if ours != theirs:
            found.append(f"{name}: fields {ours}, Rust {theirs}")
            continue
        for f in p["fields"]:
            d = getattr(cls, f["name"])
            if (d.offset, d.size) != (f["offset"], f["size"]):
                found.append(
                    f"{name}.{f['name']}: offset {d.offset} size {d.size}, "
                    f"Rust offset {f['offset']} size {f['size']}"
                )
    for name in sorted(set(PAYLOADS) - seen):
        found.append(f"{name}: not a payload of the Rust build")
    for key, theirs in rust["services"].items():
        ours = SETTINGS.get(key)
        if ours != theirs:
            found.append(f"service setting {key}: {ours!r}, Rust {theirs!r}")
    return found


def main() -> int:
    found = differences(json.load(sys.stdin))
    for line in found:
        print(f"acrl_node: layout differs: {line}", file=sys.stderr)
    if not found:
        print(f"acrl_node: {len(PAYLOADS)} payloads and the service settings match the Rust build")
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
