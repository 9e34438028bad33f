#!/usr/bin/env python3
"""Reads a `vtm-record --profile ros2` recording with the pure-Python ROS 2
bag reader (PyPI `rosbags`; no ROS 2 installed) and prints one JSON object:
per topic its ROS 2 type, the message count the reader's index gives and
the count of messages it deserialized, and the first and last message of
every topic, deserialized with the types the recording itself declares
(its ros2msg schemas: the type store starts empty). Image data is given as
its length, first bytes and byte sum; String data parsed as JSON.
`--check` only loads the package (exit 3 if it is missing)."""

import json
import sys
from pathlib import Path


def plain(v, field=""):
    """A deserialized message as JSON-able values."""
    if hasattr(v, "__dataclass_fields__"):
        out = {}
        for k in v.__dataclass_fields__:
            if k == "__msgtype__":
                continue
            out[k] = plain(getattr(v, k), k)
        return out
    if hasattr(v, "dtype"):  # a numpy array
        if field == "data" and str(v.dtype) == "uint8":
            b = bytes(v)
            return {"len": len(b), "head": list(b[:16]), "sum": sum(b) % (1 << 32)}
        return [float(x) for x in v.tolist()]
    if isinstance(v, (list, tuple)):
        return [plain(x) for x in v]
    return v


def main():
    try:
        import rosbags
        from rosbags.highlevel import AnyReader
        from rosbags.typesys import Stores, get_typestore
    except ImportError as e:
        print(json.dumps({"error": f"the rosbags package is not importable: {e}"}))
        return 3
    if sys.argv[1:] == ["--check"]:
        print(json.dumps({"ok": True}))
        return 0
    from importlib.metadata import version

    path = Path(sys.argv[1])
    topics = {}
    with AnyReader([path], default_typestore=get_typestore(Stores.EMPTY)) as reader:
        for c in reader.connections:
            topics[c.topic] = {"type": c.msgtype, "count": c.msgcount, "read": 0}
        for c, log_ns, raw in reader.messages():
            msg = plain(reader.deserialize(raw, c.msgtype))
            if c.msgtype == "std_msgs/msg/String":
                msg = {"data": json.loads(msg["data"])}
            t = topics[c.topic]
            t["read"] += 1
            entry = {"log_ns": log_ns, "msg": msg}
            t.setdefault("first", entry)
            t["last"] = entry
    print(json.dumps({"rosbags": version("rosbags"), "topics": topics}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
