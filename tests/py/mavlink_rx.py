"""Receives MAVLink from `scfuse stream --mavlink ...` with pymavlink, a real MAVLink
implementation, and prints each VISION_POSITION_ESTIMATE and HEARTBEAT as one JSON line.

usage: mavlink_rx.py WHERE [IDLE_S] [MAX_S]
WHERE: a UDP port to listen on (for `udpout:`), `tcpin:HOST:PORT` (a server for `tcpout:`)
or `file:PATH` (what `file:PATH` recorded, a `.tlog` too: read to its end).
Prints "ready" once listening; exits after IDLE_S seconds without a message (once one has
arrived) or after MAX_S seconds in all.
"""
import json
import os
import socket
import sys
import time

os.environ["MAVLINK20"] = "1"  # decode MAVLink 2 extension fields (covariance, reset_counter)
from pymavlink import mavutil  # noqa: E402

where = sys.argv[1]
idle_s = float(sys.argv[2]) if len(sys.argv) > 2 else 3.0
max_s = float(sys.argv[3]) if len(sys.argv) > 3 else 120.0
recording = where.startswith("file:")
if recording:
    # Frames as they went on the wire, or a telemetry log (.tlog: each after its time).
    path = where[len("file:"):]
    conn = mavutil.mavlink_connection(path, dialect="common", notimestamps=not path.endswith(".tlog"))
elif where.startswith("tcpin:"):
    conn = mavutil.mavlink_connection(where, dialect="common")
else:
    conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{int(where)}", dialect="common")
    conn.port.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 8 << 20)
print("ready", flush=True)
start = time.time()
last = None
while True:
    now = time.time()
    if now - start > max_s or (last is not None and now - last > idle_s):
        break
    m = conn.recv_match(blocking=not recording, timeout=0.2)
    if m is None:
        if recording:
            break
        continue
    last = time.time()
    t = m.get_type()
    if t == "VISION_POSITION_ESTIMATE":
        print(json.dumps({
            "type": t, "usec": m.usec, "x": m.x, "y": m.y, "z": m.z, "yaw": m.yaw,
            "covariance": list(m.covariance), "reset_counter": m.reset_counter,
            "sysid": m.get_srcSystem(), "compid": m.get_srcComponent(),
            "mavlink2": bool(m.get_header().incompat_flags is not None),
        }), flush=True)
    elif t == "HEARTBEAT":
        print(json.dumps({"type": t, "mavtype": m.type, "autopilot": m.autopilot}), flush=True)
