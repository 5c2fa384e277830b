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


def lag_arguments(doc, seeds, lags, extra=()):
    """The command line of the scripts that move the UWB's times by lags, `[--seeds N]
    [--lags L,L,...] [--keep DIR] [--bin B]` (N defaulting to `seeds`, the lags to
    `lags`) and the `extra` options, (name, argparse keywords) pairs, parsed; `doc`'s
    first line describes it. `lags` comes back as floats."""
    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    for name, kw in extra:
        ap.add_argument(name, **kw)
    ap.add_argument("--seeds", type=int, default=seeds)
    ap.add_argument("--lags", default=lags)
    ap.add_argument("--keep", help="keep the flights in this folder (and reuse them)")
    ap.add_argument("--bin", help="the scfuse binary to run (default: target/release/scfuse)")
    a = ap.parse_args()
    a.lags = [float(x) for x in a.lags.split(",")]
    return a
