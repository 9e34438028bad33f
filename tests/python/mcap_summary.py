#!/usr/bin/env python3
"""Reads a vtm recording with the official MCAP reader (PyPI `mcap`) and
prints one JSON object: the header's profile and library, the chunk
compressions, and per topic the schema name and encoding, the message
encoding, the message count and the first and last log and publish times.
The first message of every JSON channel is decoded (and the last map), and
every JSON schema's title given. The last `foxglove.SceneUpdate` of each channel is decoded
with the protobuf runtime (PyPI `protobuf`) from the descriptors the
recording carries, and summarised per entity (`last_scene`). `--check`
only loads the packages (exit 3 if one is missing)."""

import json
import sys


def main():
    try:
        import mcap
        from mcap.reader import make_reader
        import google.protobuf  # noqa: F401 (checked here, used by scene())
    except ImportError as e:
        print(json.dumps({"error": f"the mcap or protobuf package is not importable: {e}"}))
        return 3
    if sys.argv[1:] == ["--check"]:
        print(json.dumps({"ok": True, "mcap": getattr(mcap, "__version__", "?")}))
        return 0
    path = sys.argv[1]
    with open(path, "rb") as f:
        reader = make_reader(f)
        header = reader.get_header()
        summary = reader.get_summary()
        topics = {}
        scenes = {}
        for schema, channel, message in reader.iter_messages():
            t = topics.get(channel.topic)
            if t is None:
                t = topics[channel.topic] = {
                    "schema": schema.name if schema else "",
                    "schema_encoding": schema.encoding if schema else "",
                    "message_encoding": channel.message_encoding,
                    "count": 0,
                    "first_log_ns": message.log_time,
                    "first_publish_ns": message.publish_time,
                }
                if schema and schema.encoding == "jsonschema":
                    t["schema_title"] = json.loads(schema.data).get("title")
                if channel.message_encoding == "json":
                    t["first"] = json.loads(message.data)
            if schema and schema.name == "foxglove.SceneUpdate":
                scenes[channel.topic] = (schema, message.data)
            if channel.topic == "explorer/map":
                t["last"] = json.loads(message.data)
            t["count"] += 1
            t["last_log_ns"] = message.log_time
            t["last_publish_ns"] = message.publish_time
    for topic, (schema, data) in scenes.items():
        topics[topic]["last_scene"] = scene(schema, data)
    out = {
        "mcap": getattr(mcap, "__version__", "?"),
        "profile": header.profile,
        "library": header.library,
        "compression": sorted({c.compression for c in summary.chunk_indexes}) if summary else [],
        "chunks": len(summary.chunk_indexes) if summary else 0,
        "summary_counts": {
            summary.channels[cid].topic: n
            for cid, n in summary.statistics.channel_message_counts.items()
        } if summary and summary.statistics else {},
        "topics": topics,
    }
    print(json.dumps(out))
    return 0


def decoder(schema):
    """The message class of a protobuf schema, built from the
    FileDescriptorSet the recording carries (dependencies first)."""
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

    files = descriptor_pb2.FileDescriptorSet.FromString(schema.data).file
    pool = descriptor_pool.DescriptorPool()
    added, pending = set(), list(files)
    while pending:
        ready = [f for f in pending if all(d in added for d in f.dependency)]
        if not ready:
            raise ValueError(f"{schema.name}: descriptors with unmet dependencies")
        for f in ready:
            pool.Add(f)
            added.add(f.name)
            pending.remove(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))


def scene(schema, data):
    """A SceneUpdate summarised: deletions, and per entity its frame, the
    count of each primitive, its texts and its metadata."""
    msg = decoder(schema).FromString(data)
    entities = {}
    for e in msg.entities:
        entities[e.id] = {
            "frame_id": e.frame_id,
            "spheres": len(e.spheres),
            "arrows": len(e.arrows),
            "lines": len(e.lines),
            "texts": [t.text for t in e.texts],
            "metadata": {kv.key: kv.value for kv in e.metadata},
        }
    return {"deletions": len(msg.deletions), "entities": entities}


if __name__ == "__main__":
    sys.exit(main())
