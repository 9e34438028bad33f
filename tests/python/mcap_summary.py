#!/usr/bin/env python3
"""Reads a vtm recording with the official MCAP reader (PyPI `mcap`) and
prints one JSON object: the header's profile and library, the chunk
compressions, and per topic the schema name and encoding, the message
encoding, the message count and the first and last log and publish times.
The first message of every JSON channel is decoded, and every JSON schema's
title given. `--check` only loads the package (exit 3 if it is missing)."""

import json
import sys


def main():
    try:
        import mcap
        from mcap.reader import make_reader
    except ImportError as e:
        print(json.dumps({"error": f"the mcap package is not importable: {e}"}))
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
            t["count"] += 1
            t["last_log_ns"] = message.log_time
            t["last_publish_ns"] = message.publish_time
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


if __name__ == "__main__":
    sys.exit(main())
