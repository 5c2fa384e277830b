#!/usr/bin/env python3
"""How long `scfuse fuse`'s fusing thread sleeps, waiting for its readers or its writer.

    python3 bench/fuser_sleep.py FLIGHT BIN [BIN ...] [--runs N]

FLIGHT is a folder that `scfuse simulate` wrote (plan.csv, uwb.csv, vo.csv). Each BIN runs
`fuse` on it N times (default 10), in turns, under `perf record -a -e sched:sched_switch`
(Linux; needs the permission to trace the scheduler, as root has). The fusing thread is
the process's main thread. From the switches of every CPU the script takes, per run:

- the run's span, from the first switch of the process to its last;
- the fusing thread's sleep: the time it was switched out in state S (waiting on a
  channel or a join), in all, in the first 30 % of the span (waiting for the first
  chunks) and in the last 15 % (waiting for the writer and the output's replacement);
- its time switched out in state D (uninterruptible: page faults waiting on a lock,
  the file system).

and prints each binary's medians. The sleep shows where the critical path stands idle,
which neither the instruction counts of callgrind nor the wall time on a machine whose
speed drifts can show. No timed assertion is made: this is a measuring tool.
"""

import os
import re
import statistics
import subprocess
import sys
import tempfile

from flight import arguments, fuse_command, in_turns

SWITCH = re.compile(
    r"\[(\d+)\]\s+([\d.]+): sched:sched_switch: prev_comm=(.+?) prev_pid=(\d+) .*?"
    r"prev_state=(\S+) ==> next_comm=(.+?) next_pid=(\d+)"
)


def one_run(binary, flight, data):
    out = os.path.join(os.path.dirname(data), "fused.csv")
    cmd = ["perf", "record", "-q", "-a", "-e", "sched:sched_switch", "-o", data, "--"]
    cmd += fuse_command(binary, flight, out)
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    text = subprocess.run(
        ["perf", "script", "-i", data], check=True, capture_output=True, text=True
    ).stdout
    comm = os.path.basename(binary)[:15]
    events = []
    for line in text.splitlines():
        m = SWITCH.search(line)
        if m:
            events.append(
                (float(m.group(2)), m.group(3), int(m.group(4)), m.group(5), m.group(6), int(m.group(7)))
            )
    # The main thread's id is the process id: the lowest id of the process's threads.
    ids = [e[2] for e in events if e[1] == comm] + [e[5] for e in events if e[4] == comm]
    if not ids:
        sys.exit(f"fuser_sleep: no scheduler switch of {comm} was recorded")
    main = min(ids)
    mine = [e for e in events if comm in (e[1], e[4])]
    t0, t1 = mine[0][0], mine[-1][0]
    span = t1 - t0
    out_since, sleeps = None, []
    for t, _, prev, state, _, nxt in events:
        if prev == main:
            out_since = (t, state)
        elif nxt == main and out_since is not None:
            since, st = out_since
            sleeps.append((since - t0, t - since, st))
            out_since = None
    s_all = sum(d for _, d, st in sleeps if st == "S")
    s_first = sum(d for at, d, st in sleeps if st == "S" and at < 0.3 * span)
    s_last = sum(d for at, d, st in sleeps if st == "S" and at > 0.85 * span)
    d_all = sum(d for _, d, st in sleeps if st == "D")
    return [1e3 * x for x in (span, s_all, s_first, s_last, d_all)]


def main():
    a = arguments(__doc__, 10)
    results = {b: [] for b in a.bins}
    with tempfile.TemporaryDirectory() as d:
        data = os.path.join(d, "sched.data")
        for b in in_turns(a.bins, a.runs):
            results[b].append(one_run(b, a.flight, data))
    for b in a.bins:
        cols = [statistics.median(c) for c in zip(*results[b])]
        print(
            f"{b}: span {cols[0]:.1f} ms; the fusing thread asleep {cols[1]:.2f} ms "
            f"({cols[2]:.2f} in the first 30 %, {cols[3]:.2f} in the last 15 %), "
            f"in D {cols[4]:.2f} ms (medians of {a.runs})"
        )


if __name__ == "__main__":
    main()
