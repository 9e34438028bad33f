#!/usr/bin/env python3
"""Writes the golden recordings of vtm-record's reader tests with the Python
`mcap` writer (an implementation independent of vtm-record's writer):

    python3 services/record/tests/golden/make.py services/record/tests/golden

recording-zstd.mcap (zstd chunks of at most 200 bytes, so several chunks)
and recording-lz4.mcap (lz4, one chunk) hold the same messages, in order:
odometry, compass, an unknown channel, a decision, odometry that is not
JSON, the explorer's map, the true pose. `src/reader/tests.rs` states what
the reader must make of each; the files are committed, and a change of the
reader that reads them otherwise breaks old recordings.
"""

import json
import sys
from pathlib import Path

from mcap.writer import CompressionType, Writer

ODOMETRY = {
    "seq": 7, "time_ns": 1000000000, "x_m": 1.5, "y_m": -0.25,
    "heading_rad": 0.5, "forward_mps": 0.3, "turn_rate_radps": -0.1,
    "left_wheel_mps": 0.28, "right_wheel_mps": 0.32, "battery_v": 12.5,
    "stall_bumpers": 0, "flags": 3, "session": 2,
}
COMPASS = {
    "seq": 8, "time_ns": 1050000000, "azimuth_deg": 271.5, "pitch_deg": 1.0,
    "roll_deg": -2.0, "error_bits": 0, "flags": 1,
}
DECISION = {
    "crossing_seq": 3, "vision_session": 2, "time_ns": 1100000000, "kind": 1,
    "_reserved": 0, "azimuth_deg": 90.0,
}
TRUTH = {
    "seq": 9, "time_ns": 1150000000, "east_m": 4.0, "north_m": 5.0,
    "yaw_rad": 1.25, "forward_mps": 0.3, "turn_rate_radps": 0.0,
}


def write(path: Path, compression: CompressionType, chunk_size: int) -> None:
    with open(path, "wb") as f:
        w = Writer(f, chunk_size=chunk_size, compression=compression)
        w.start(profile="", library="golden make.py")

        def channel(topic: str, schema: str) -> int:
            sid = w.register_schema(name=schema, encoding="jsonschema", data=b"{}")
            return w.register_channel(topic=topic, message_encoding="json", schema_id=sid)

        odo = channel("base/odometry", "vtm.Odometry.v1")
        compass = channel("base/compass", "vtm.CompassHeading.v1")
        lidar = channel("lidar/scan", "x.Scan")
        decision = channel("explorer/decision", "vtm.ExitDecision.v1")
        map_ = channel("explorer/map", "vtm-map/1")
        truth = channel("sim/ground_truth", "vtm.GroundTruthPose.v1")
        msgs = [
            (odo, 10, json.dumps(ODOMETRY).encode()),
            (compass, 20, json.dumps(COMPASS).encode()),
            (lidar, 30, b"{}"),
            (decision, 40, json.dumps(DECISION).encode()),
            (odo, 50, b"not json"),
            (map_, 60, b'{"format":"vtm-map/1"}'),
            (truth, 70, json.dumps(TRUTH).encode()),
        ]
        for seq, (chan, t, data) in enumerate(msgs):
            w.add_message(channel_id=chan, log_time=t, data=data, publish_time=t, sequence=seq)
        w.finish()


def main() -> None:
    out = Path(sys.argv[1] if len(sys.argv) > 1 else ".")
    write(out / "recording-zstd.mcap", CompressionType.ZSTD, 200)
    write(out / "recording-lz4.mcap", CompressionType.LZ4, 1 << 20)


if __name__ == "__main__":
    main()
