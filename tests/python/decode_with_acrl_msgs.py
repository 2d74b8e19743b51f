"""Decodes every message of a recording as a ROS 2 system with the `acrl_msgs` package would:
the project's types from the package's `.msg` files (ros2/acrl_msgs/msg), the standard ones
(sensor_msgs, diagnostic_msgs, rcl_interfaces) from ROS 2 Humble's own definitions, both
through the rosbags type system. Prints one JSON object: messages decoded per type, and the
`theta` of every acrl_msgs/msg/JointState in file order.

    python decode_with_acrl_msgs.py PACKAGE_DIR RECORDING.mcap
"""

import json
import sys
from pathlib import Path

from mcap.reader import make_reader
from rosbags.typesys import Stores, get_typestore, get_types_from_msg


def main(package, recording):
    store = get_typestore(Stores.ROS2_HUMBLE)
    types = {}
    for msg in sorted(Path(package, "msg").glob("*.msg")):
        types.update(get_types_from_msg(msg.read_text(), f"acrl_msgs/msg/{msg.stem}"))
    store.register(types)
    decoded, theta = {}, []
    with open(recording, "rb") as f:
        for schema, _channel, message in make_reader(f).iter_messages(log_time_order=False):
            m = store.deserialize_cdr(message.data, schema.name)
            decoded[schema.name] = decoded.get(schema.name, 0) + 1
            if schema.name == "acrl_msgs/msg/JointState":
                theta.append(float(m.theta[0]))
    print(json.dumps({"decoded": decoded, "theta": theta}))


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
