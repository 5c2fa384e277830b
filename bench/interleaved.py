#!/usr/bin/env python3
"""Wall time of `scfuse fuse` for several binaries, run in turns.

    python3 bench/interleaved.py FLIGHT BIN [BIN ...] [--runs N]

FLIGHT is a folder that `scfuse simulate` wrote (plan.csv, uwb.csv, vo.csv). Each round
runs `fuse` once with every BIN, in an order that reverses from one round to the next, so
that the machine's drift (tens of percent from minute to minute on the 2-core machine of
the README) falls on all of them alike. Prints each binary's 10th percentile, first
quartile, median and best over N rounds (default 60). Compare builds within one run of
this script, never across runs.
"""

import os
import subprocess
import tempfile
import time

from flight import arguments, fuse_command, in_turns


def main():
    a = arguments(__doc__, 60)
    times = {b: [] for b in a.bins}
    with tempfile.TemporaryDirectory() as d:
        for b in in_turns(a.bins, a.runs):
            out = os.path.join(d, f"fused-{a.bins.index(b)}.csv")
            cmd = fuse_command(b, a.flight, out)
            t0 = time.perf_counter()
            subprocess.run(cmd, check=True, stderr=subprocess.DEVNULL)
            times[b].append(time.perf_counter() - t0)
    for b in a.bins:
        v = sorted(times[b])
        q = lambda p: 1e3 * v[int(p * (len(v) - 1))]
        print(
            f"{b}: p10 {q(0.1):.1f} ms, p25 {q(0.25):.1f}, median {q(0.5):.1f}, "
            f"best {1e3 * v[0]:.1f} ({a.runs} rounds)"
        )


if __name__ == "__main__":
    main()
