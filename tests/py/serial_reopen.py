"""Plays a flight to `scfuse stream --mavlink serial:...` over a pseudo-terminal that is
unplugged and plugged back in, as a USB serial adapter to a flight controller can be.

usage: serial_reopen.py SCFUSE PLAN RECORDS DIR

The link's path DIR/tty is a symlink to the slave side of a pty. The records are fed to
the stream over FEED_S seconds of wall time; UNPLUG_S seconds in, the pty is closed (the
stream's writes then fail), and PLUG_S seconds later a new pty takes the same path. The
MAVLink messages read from each pty are decoded with pymavlink. Prints one JSON line: the
VISION_POSITION_ESTIMATE messages read before and after, scfuse's exit code and its
standard error.
"""
import json
import os
import subprocess
import sys
import threading
import time
import tty

os.environ["MAVLINK20"] = "1"
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

FEED_S, UNPLUG_S, PLUG_S = 4.0, 1.5, 0.5

scfuse, plan, records, folder = sys.argv[1:5]
path = os.path.join(folder, "tty")


def plug():
    """A new pty whose slave is at `path`; returns its master and slave fds."""
    master, slave = os.openpty()
    tty.setraw(slave)
    tmp = path + ".new"
    if os.path.lexists(tmp):
        os.remove(tmp)
    os.symlink(os.ttyname(slave), tmp)
    os.replace(tmp, path)
    return master, slave


counts = [0, 0]


def read(master, k):
    parser = mavlink2.MAVLink(None)
    parser.robust_parsing = True
    while True:
        try:
            data = os.read(master, 65536)
        except OSError:
            return
        if not data:
            return
        for m in parser.parse_buffer(data) or []:
            if m.get_type() == "VISION_POSITION_ESTIMATE":
                counts[k] += 1


master, slave = plug()
first = threading.Thread(target=read, args=(master, 0), daemon=True)
first.start()
proc = subprocess.Popen(
    [scfuse, "stream", "--plan", plan, "--mavlink", f"serial:{path}:57600"],
    stdin=subprocess.PIPE,
    stdout=subprocess.DEVNULL,
    stderr=subprocess.PIPE,
)
with open(records, "rb") as f:
    lines = f.read().splitlines(keepends=True)


def feed():
    start = time.monotonic()
    steps = 200
    for k in range(steps):
        chunk = lines[k * len(lines) // steps:(k + 1) * len(lines) // steps]
        proc.stdin.write(b"".join(chunk))
        proc.stdin.flush()
        time.sleep(max(0.0, start + FEED_S * (k + 1) / steps - time.monotonic()))
    proc.stdin.close()


feeder = threading.Thread(target=feed)
feeder.start()
time.sleep(UNPLUG_S)
os.close(master)
os.close(slave)
first.join()
time.sleep(PLUG_S)
master, slave = plug()
second = threading.Thread(target=read, args=(master, 1), daemon=True)
second.start()
feeder.join()
err = proc.stderr.read().decode()
code = proc.wait()
time.sleep(0.2)
print(json.dumps({"before": counts[0], "after": counts[1], "code": code, "stderr": err}))
