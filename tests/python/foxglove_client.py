#!/usr/bin/env python3
"""A minimal Foxglove WebSocket client (PyPI `websockets`): connects to
URL, waits for the server's channel advertisement, subscribes to TOPIC and
waits for one binary message-data frame on it. Prints one JSON object (the
advertised topics and schemas, the bytes of the message received). Exit 2
when nothing came within the timeout; `--check` only loads the package
(exit 3 if it is missing)."""

import asyncio
import json
import struct
import sys


async def run(url, topic, timeout):
    import websockets

    async with websockets.connect(
        url, subprotocols=["foxglove.sdk.v1", "foxglove.websocket.v1"], max_size=None
    ) as ws:
        channels = {}
        server_info = None
        while topic not in {c["topic"] for c in channels.values()}:
            msg = await asyncio.wait_for(ws.recv(), timeout)
            if isinstance(msg, str):
                m = json.loads(msg)
                if m.get("op") == "serverInfo":
                    server_info = m.get("name")
                elif m.get("op") == "advertise":
                    for c in m["channels"]:
                        channels[c["id"]] = c
        cid = next(i for i, c in channels.items() if c["topic"] == topic)
        await ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": 1, "channelId": cid}]}))
        while True:
            msg = await asyncio.wait_for(ws.recv(), timeout)
            # Message data: opcode 1, subscription id (u32 LE), log time (u64 LE), payload.
            if isinstance(msg, bytes) and msg[0] == 1 and struct.unpack_from("<I", msg, 1)[0] == 1:
                log_ns = struct.unpack_from("<Q", msg, 5)[0]
                return {
                    "server": server_info,
                    "subprotocol": ws.subprotocol,
                    "advertised": {c["topic"]: c.get("schemaName", "") for c in channels.values()},
                    "message_bytes": len(msg) - 13,
                    "log_time_ns": log_ns,
                }


def main():
    try:
        import websockets  # noqa: F401
    except ImportError as e:
        print(json.dumps({"error": f"the websockets package is not importable: {e}"}))
        return 3
    if sys.argv[1:] == ["--check"]:
        print(json.dumps({"ok": True}))
        return 0
    url, topic = sys.argv[1], sys.argv[2]
    timeout = float(sys.argv[3]) if len(sys.argv) > 3 else 30.0
    try:
        out = asyncio.run(run(url, topic, timeout))
    except asyncio.TimeoutError:
        print(json.dumps({"error": f"nothing from {url} within {timeout} s"}))
        return 2
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
