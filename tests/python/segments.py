"""Reads the segments of a run's recording with the official `mcap` reader, as a user's analysis
or Foxglove would, and prints what the tests check, as one JSON object: per segment whether it
has a summary, its message count and the ticks it holds; per data topic how many samples all
segments hold and how many distinct ones (a sample in two segments counts twice, once as
distinct), told apart by the MCAP message sequence (the sample's `seq`).

    python segments.py SEGMENT.mcap ...

The first and the last message of each topic of each segment are decoded too, by
mcap-ros2-support from the definitions the file holds, and their `seq` compared with the
message sequence: a file whose messages do not decode fails here.
"""

import json
import sys

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

DATA = ["/joint_state", "/features", "/reward", "/action", "/emg", "/feedback"]


def main(paths):
    sequences = {t: [] for t in DATA}
    segments = []
    decoder = DecoderFactory()
    for path in paths:
        with open(path, "rb") as f:
            reader = make_reader(f, decoder_factories=[decoder])
            summary = reader.get_summary()
            ticks = []
            ends = {}
            for schema, channel, message in reader.iter_messages(topics=DATA, log_time_order=False):
                sequences[channel.topic].append(message.sequence)
                if channel.topic == "/joint_state":
                    ticks.append(message.sequence)
                first, _ = ends.setdefault(channel.topic, ((schema, channel, message), None))
                ends[channel.topic] = (first, (schema, channel, message))
        for topic, pair in ends.items():
            for schema, channel, message in pair:
                decoded = decoder.decoder_for(channel.message_encoding, schema)(message.data)
                if decoded.seq % 2**32 != message.sequence:
                    sys.exit(f"{path}: {topic}: seq {decoded.seq} is message sequence {message.sequence}")
        segments.append({
            "path": path,
            "summary": summary is not None,
            "messages": summary.statistics.message_count if summary and summary.statistics else None,
            "first_tick": min(ticks) if ticks else None,
            "last_tick": max(ticks) if ticks else None,
        })
    topics = {
        topic[1:]: {
            "count": len(s),
            "distinct": len(set(s)),
            "min": min(s) if s else None,
            "max": max(s) if s else None,
        }
        for topic, s in sequences.items()
    }
    print(json.dumps({"segments": segments, "topics": topics}))


if __name__ == "__main__":
    main(sys.argv[1:])
