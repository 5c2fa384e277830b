"""What the bench scripts share: their command line, the order of their runs, and the
`scfuse fuse` command on a simulated flight."""

import argparse
import os


def fuse_command(binary, flight, out):
    """`binary fuse` on the plan, UWB and VO logs that `scfuse simulate` wrote to the folder
    `flight`, writing the fused rows to `out`."""
    return [
        binary, "fuse",
        "--plan", os.path.join(flight, "plan.csv"),
        "--uwb", os.path.join(flight, "uwb.csv"),
        "--vo", os.path.join(flight, "vo.csv"),
        "--out", out,
    ]


def arguments(doc, runs):
    """The command line both scripts take, `FLIGHT BIN [BIN ...] [--runs N]` (N defaulting
    to `runs`), parsed; `doc`'s first line describes it."""
    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    ap.add_argument("flight")
    ap.add_argument("bins", nargs="+")
    ap.add_argument("--runs", type=int, default=runs)
    return ap.parse_args()


def in_turns(bins, runs):
    """Each binary once a round for `runs` rounds, the order reversed every other round, so
    that the machine's drift falls on all of them alike."""
    for i in range(runs):
        yield from (bins if i % 2 == 0 else bins[::-1])
