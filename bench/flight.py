"""What the bench scripts share: the `scfuse fuse` command on a simulated flight."""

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
