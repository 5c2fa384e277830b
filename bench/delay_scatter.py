#!/usr/bin/env python3
"""How well the delay estimate knows its own error (README, "A UWB delay left in the logs").

For each scenario, simulates worst-case flights (seeds 1..N), moves the UWB's times by
each lag, and over the first 60 s (the opening check's `time.delay_check_s`) compares the
estimate `scfuse inspect --json` reads with the lag: the RMS of its errors, the mean of
the standard errors it gives itself, the largest error in those standard errors. It then
runs `scfuse fuse` on the whole flight and counts the runs that warned of a delay.

    cargo build --release
    python3 bench/delay_scatter.py [--seeds 24] [--lags 0,0.05,0.1,0.2] [--keep DIR] [--bin B]

`--bin` runs another build of scfuse: one from before the standard error (commit 41e4739)
prints the warnings its fixed 0.1 s floor gave, with dashes for the standard errors.

Scenarios: the default lab and examples/stress/{uwb-noise-2x,uwb-10hz,uwb-7hz}.toml.
About twenty seconds for 24 seeds and four lags.
"""
import json
import math
import os
import subprocess
import tempfile

from flight import lag_arguments

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BIN = [os.path.join(ROOT, "target", "release", "scfuse")]
SCENARIOS = ["default", "uwb-noise-2x", "uwb-10hz", "uwb-7hz"]
WINDOW_S = 60.0


def run(args):
    return subprocess.run(BIN + args, capture_output=True, text=True, check=False)


def simulate(base, scenario, seed):
    d = os.path.join(base, f"{scenario}-{seed}")
    if not os.path.exists(os.path.join(d, "uwb.csv")):
        args = ["simulate", "--seed", str(seed), "--out", d]
        if scenario != "default":
            args += ["--scenario", os.path.join(ROOT, "examples", "stress", scenario + ".toml")]
        r = run(args)
        if r.returncode != 0:
            raise SystemExit(f"simulate failed: {r.stderr.strip()}")
    return d


def moved(src, dst, shift, until):
    """`src` with its times moved by `shift`, the rows before `until` only."""
    with open(src) as f, open(dst, "w") as g:
        g.write(f.readline())
        for line in f:
            t, rest = line.split(",", 1)
            t = float(t) + shift
            if t < until:
                g.write(f"{t:.6f},{rest}")


def one(d, lag):
    o = os.path.join(d, f"lag-{lag}")
    os.makedirs(o, exist_ok=True)
    for name, shift, until in (
        ("uwb-60.csv", lag, WINDOW_S), ("vo-60.csv", 0.0, WINDOW_S),
        ("uwb.csv", lag, math.inf),
    ):
        moved(os.path.join(d, name.replace("-60", "")), os.path.join(o, name), shift, until)
    r = run(["inspect", "--uwb", f"{o}/uwb-60.csv", "--vo", f"{o}/vo-60.csv", "--json"])
    delay = json.loads(r.stdout)["delay"]
    f = run(["fuse", "--plan", f"{d}/plan.csv", "--uwb", f"{o}/uwb.csv", "--vo",
             f"{d}/vo.csv", "--out", f"{o}/fused.csv"])
    if f.returncode != 0:
        raise SystemExit(f"fuse failed: {f.stderr.strip()}")
    warned = "the UWB looks" in f.stderr
    if delay is None:
        return None, None, warned
    return delay["uwb_delay_s"] - lag, delay.get("standard_error_s"), warned


def main():
    a = lag_arguments(__doc__, 24, "0,0.05,0.1,0.2")
    if a.bin:
        BIN[0] = a.bin
    base = a.keep or tempfile.mkdtemp(prefix="scfuse-delay-")
    print(f"{'scenario':<14}{'lag s':>6}{'flights':>8}{'rms err s':>10}{'mean se s':>10}"
          f"{'max |z|':>8}{'warned':>7}")
    for scenario in SCENARIOS:
        for lag in a.lags:
            rows = [one(simulate(base, scenario, s), lag) for s in range(1, a.seeds + 1)]
            errs = [e for e, _, _ in rows if e is not None]
            ses = [(e, se) for e, se, _ in rows if e is not None and se is not None]
            rms = math.sqrt(sum(e * e for e in errs) / len(errs))
            # A build without standard errors gives none: dashes.
            mse = f"{sum(se for _, se in ses) / len(ses):.3f}" if ses else "-"
            z = f"{max(abs(e / se) for e, se in ses):.1f}" if ses else "-"
            warned = sum(w for _, _, w in rows)
            print(f"{scenario:<14}{lag:>6.2f}{len(rows):>8}{rms:>10.3f}{mse:>10}{z:>8}"
                  f"{warned:>7}")
    if not a.keep:
        subprocess.run(["rm", "-rf", base], check=False)


if __name__ == "__main__":
    main()
