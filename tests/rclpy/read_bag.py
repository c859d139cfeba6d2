"""Opens a rosbag2 folder with rosbags (pure Python, independent of ours and of rosbag2)
and prints, as one JSON line, the bag's version, storage and duration, and each topic's
type, message count, type hash and the QoS its publishers offered."""

import json
import sys
from pathlib import Path

from rosbags.rosbag2 import Reader
from ruamel.yaml import YAML


def main(path):
    info = YAML(typ="safe").load(Path(path, "metadata.yaml"))["rosbag2_bagfile_information"]
    with Reader(Path(path)) as reader:
        topics = {}
        for c in reader.connections:
            qos = c.ext.offered_qos_profiles
            topics[c.topic] = {
                "type": c.msgtype,
                "count": c.msgcount,
                "hash": c.digest,
                "serialization": c.ext.serialization_format,
                "qos": [
                    {
                        "reliability": q.reliability.name.lower(),
                        "durability": q.durability.name.lower(),
                        "history": q.history.name.lower(),
                        "depth": q.depth,
                    }
                    for q in qos
                ],
            }
        print(
            json.dumps(
                {
                    "storage": info["storage_identifier"],
                    "version": info["version"],
                    "ros_distro": reader.ros_distro,
                    "duration_ns": reader.duration,
                    "message_count": reader.message_count,
                    "files": info["relative_file_paths"],
                    "topics": topics,
                }
            )
        )


if __name__ == "__main__":
    main(sys.argv[1])
