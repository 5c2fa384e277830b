"""Sends a simulated flight's logs as `examples/bridge/scfuse_bridge.py` would send them live,
one JSON record a line in time order on stdout, the bridge started again at every VO reboot.

usage: bridge_replay.py DIR MODE
DIR holds `scfuse simulate --closed-loop` logs: each change of the VO log's `reset` is a
T265 reboot into a new frame. MODE `restarted`: the bridge as it is, each start taking its
own `reset` (`boot_session`, here the flight's time on a wall clock). MODE `from-zero`: a
bridge that began at 0 at every start, as before session 28.
"""
import csv
import json
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "examples", "bridge"))
import scfuse_bridge as b  # noqa: E402

src, mode = sys.argv[1], sys.argv[2]
recs = []
vo = None
last = None
with open(os.path.join(src, "vo.csv")) as f:
    for r in csv.DictReader(f):
        t = float(r["t_s"])
        if r["reset"] != last:
            # The bridge starts (again): a new recorder, on the wall clock of this moment.
            last = r["reset"]
            b.boot_session = lambda t=t: int((1.7e9 + t) * 1000)
            vo = b.VoRecorder() if mode == "restarted" else b.VoRecorder(reset=0)
        x, y = float(r["x_mm"]), float(r["y_mm"])
        # The T265's axes: x right, y up, z backwards (the bridge maps them back).
        pose = (-y / 1000.0, 1.0, -x / 1000.0)
        recs.append((t, 1, vo.record(t, pose, (1.0, 0.0, 0.0, 0.0), int(r["confidence"]))))
with open(os.path.join(src, "uwb.csv")) as f:
    for r in csv.DictReader(f):
        t = float(r["t_s"])
        recs.append((t, 0, b.uwb_record(t, float(r["x_mm"]), float(r["y_mm"]))))
# SPEC §2: on equal times the UWB sample first.
recs.sort(key=lambda k: (k[0], k[1]))
for _, _, r in recs:
    print(json.dumps(r))
