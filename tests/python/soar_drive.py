#!/usr/bin/env python3
"""Drive an ARCOS server with the independent `soar` client (PyPI `soar`, soar/robot/arcos.py).

Usage: soar_drive.py URL | --check
  URL is a serial device / pty path, or socket://HOST:PORT for TCP; --check only imports.

soar's own connect() is used unchanged (CLOSE, reopen, SYNC0/1/2, OPEN, SONAR, its pulse and
update threads). Its `Serial` constructor is pointed at pyserial's serial_for_url so that the
same code also reaches a TCP server. The script then commands:
  ENABLE 1; VEL 300 mm/s for 2 s; VEL 0 for 1.5 s; RVEL 30 deg/s for 3 s; RVEL 0 for 1.5 s
and prints one JSON object with the SIP poses (mm, mm, degrees; 15-bit positions unwrapped)
sampled at the phase boundaries, the measured time between each command and its stop, and the
identity strings of the SYNC2 echo.
Exit code 0 on success, 2 when soar/pyserial are missing, 1 on any other failure.
"""
import json
import sys
import time

try:
    import serial
    import soar  # noqa: F401
except ImportError as e:  # pragma: no cover - reported to the Rust test
    print(json.dumps({"error": "missing python package: %s" % e}))
    sys.exit(2)

try:
    import soar.robot.arcos as arcos
except ImportError:
    # soar/robot/arcos.py takes only `printerr` from soar.client, which also loads soar's
    # GUI (tkinter, matplotlib). Where those are missing (Debian's python3 has no tkinter),
    # stand in for soar.client with that one function; the ARCOS client itself is unchanged.
    import types

    shim = types.ModuleType("soar.client")

    def printerr(*args, **kwargs):
        print(*args, file=sys.stderr, **kwargs)

    shim.printerr = printerr
    sys.modules["soar.client"] = shim
    import soar.robot.arcos as arcos


def _serial_for_url(port=None, **kw):
    return serial.serial_for_url(port, **kw)


arcos.Serial = _serial_for_url


class Unwrapper:
    """15-bit odometry unwrap as in the ARCOS reference (mask bit 15, +-0x1000 rule)."""

    def __init__(self):
        self.last = None
        self.acc = 0

    def feed(self, raw):
        x = raw & 0x7FFF
        if self.last is None:
            self.acc = x - 0x8000 if x >= 0x4000 else x
        else:
            d = x - self.last
            if d > 0x1000:
                d -= 0x8000
            elif d < -0x1000:
                d += 0x8000
            self.acc += d
        self.last = x
        return self.acc


def main():
    if sys.argv[1:] == ["--check"]:
        print(json.dumps({"soar": soar.__version__, "pyserial": serial.VERSION}))
        return 0
    if len(sys.argv) != 2:
        print(json.dumps({"error": "usage: soar_drive.py URL"}))
        return 1
    url = sys.argv[1]
    client = arcos.ARCOSClient(timeout=1.0, write_timeout=1.0)
    # soar's sync() returns the SYNC2 echo; capture it by wrapping.
    echo = {}
    orig_sync = client.sync

    def sync_and_keep(*a, **k):
        pkt = orig_sync(*a, **k)
        echo["sync2"] = pkt
        return pkt

    client.sync = sync_and_keep
    t0 = time.monotonic()
    client.connect(forced_ports=[url])
    connect_s = time.monotonic() - t0
    raw = echo.get("sync2", [])
    strings = bytes(raw[4:-2]).split(b"\0") if raw else []
    ident = [s.decode("latin-1") for s in strings[:3]]

    ux, uy = Unwrapper(), Unwrapper()

    def pose():
        # Wait for a fresh SIP (bounded by soar's own 1 s timeout logic).
        client.wait_or_timeout(client.standard_event, 2.0, "no SIP")
        s = client.standard
        th = s["THPOS"]
        if th >= 0x8000:
            th -= 0x10000
        return {
            "x_mm": ux.feed(s["XPOS"]),
            "y_mm": uy.feed(s["YPOS"]),
            "th_deg": th * 360.0 / 4096.0,
            "flags": s["FLAGS"],
        }

    def hold(seconds):
        end = time.monotonic() + seconds
        last = pose()
        while time.monotonic() < end:
            last = pose()
        return last

    samples = {"start": pose()}
    client.send_command(arcos.ENABLE, 1)
    samples["enabled"] = hold(0.5)
    # soar's send_command waits for its update thread to release the port lock (up to one SIP
    # period), so each command's time is taken right after the write returns.
    timing = {}
    client.send_command(arcos.VEL, 300)
    t_on = time.monotonic()
    samples["straight"] = hold(2.0)
    client.send_command(arcos.VEL, 0)
    timing["vel_s"] = time.monotonic() - t_on
    samples["stopped"] = hold(1.5)
    client.send_command(arcos.RVEL, 30)
    t_on = time.monotonic()
    samples["turning"] = hold(3.0)
    client.send_command(arcos.RVEL, 0)
    timing["rvel_s"] = time.monotonic() - t_on
    samples["end"] = hold(1.5)
    client.disconnect()
    print(json.dumps({"identity": ident, "connect_s": connect_s, "timing": timing, "samples": samples}))
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except Exception as e:  # reported as JSON for the Rust test
        print(json.dumps({"error": "%s: %s" % (type(e).__name__, e)}))
        sys.exit(1)
