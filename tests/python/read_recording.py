"""Reads a recording as ROS 2 tools do (the `mcap` reader with mcap-ros2-support's decoder,
which decodes each message by the `ros2msg` definition the file holds) and prints what the
tests check, as one JSON object: the profile, the chunks' compression, and per topic its
schema, how many messages decoded, and a few fields of the standard topics.

    python read_recording.py RECORDING.mcap
"""

import collections
import json
import sys

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


def main(path):
    topics = collections.OrderedDict()
    joint_states, diagnostics, rosout = [], set(), []
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        summary = reader.get_summary()
        compression = sorted({c.compression for c in summary.chunk_indexes})
        for schema, channel, _message, decoded in reader.iter_decoded_messages(log_time_order=False):
            t = topics.setdefault(channel.topic, {"schema": schema.name, "messages": 0})
            t["messages"] += 1
            if channel.topic == "/joint_states":
                joint_states.append([decoded.name, decoded.position])
            elif channel.topic == "/diagnostics":
                for s in decoded.status:
                    values = {kv.key: kv.value for kv in s.values}
                    diagnostics.add((s.name, s.level, values["state"]))
            elif channel.topic == "/rosout":
                rosout.append({"level": decoded.level, "name": decoded.name, "msg": decoded.msg})
    print(json.dumps({
        "profile": header.profile,
        "compression": compression,
        "topics": topics,
        "joint_states": joint_states,
        "diagnostics": sorted(diagnostics),
        "rosout": rosout,
    }))


if __name__ == "__main__":
    main(sys.argv[1])
