#!/usr/bin/env python3
"""Self-corrective on random facilities other than the paper's laboratory.

Each facility is drawn from its seed: a hall of 3 to 20 m, 4 to 12 stops, 4 anchors just
outside its corners, a cruise speed of 0.2 to 1.2 m/s, hovers of 2 to 8 s, UWB at 10 to 40
Hz with ranges of σ 40 to 120 mm, VO at 30 to 200 Hz. Set "good" (seeds 0-23): the
simulator's best or worst case, its VO loss confined to one stop. Set "bad" (seeds
100-123): the worst case over two stops at a scale of 0.7-0.8, and the VO's scale off by
up to 10 % everywhere. Every flight is simulated, fused with each configuration given
(`spec` for the defaults, `method=M` for another method, `beta=B` for a fixed β in mm,
or a TOML file) and scored with `scfuse eval`; the means over each set are printed, and how many
of its flights `fuse` warned that β is below the filtered UWB's noise. With `--per-flight`,
a second table gives each flight's facility and its stop error under every configuration:
where a configuration loses, and on which halls, rates and noise levels.

    cargo build --release
    python3 bench/facilities.py spec examples/beta-noise.toml
    python3 bench/facilities.py --per-flight method=vo examples/hover-anchor.toml

takes about a minute per configuration on two cores.
"""

import argparse
import json
import math
import os
import random
import statistics
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor

SETS = {"good": range(0, 24), "bad": range(100, 124)}


def pts(points):
    return "[" + ", ".join("[" + ", ".join(f"{v:.1f}" for v in p) + "]" for p in points) + "]"


def scenario(seed):
    """The scenario TOML of facility `seed`, its case, and what it is in a few words (the
    stops' extent, UWB rate and noise, VO rate, cruise, hovers)."""
    rng = random.Random(seed)
    bad = seed >= 100
    w = rng.choice([3000, 6000, 10000, 20000])
    h = rng.choice([3000, 6000, 10000])
    n = rng.randint(4, 12)
    stops = []
    while len(stops) < n:
        p = [rng.uniform(0.1 * w, 0.9 * w), rng.uniform(0.1 * h, 0.9 * h)]
        if all(math.dist(p, q) > 400 for q in stops):
            stops.append(p)
    cruise = rng.choice([200, 400, 800, 1200])
    accel = rng.choice([200, 400, 800])
    hover = rng.choice([2.0, 3.0, 5.0, 8.0])
    uwb_hz = rng.choice([10.0, 15.0, 27.0, 40.0])
    range_sd = rng.choice([40.0, 82.0, 120.0])
    vo_hz = rng.choice([30.0, 60.0, 200.0])
    anchors = [[w + 500, -500, 2000], [w + 500, h + 500, 2000], [-500, h + 500, 2000], [-500, -500, 2000]]
    case = "worst" if bad else rng.choice(["best", "worst"])
    closed = str(rng.random() < 0.5).lower()
    wobble = rng.choice([2.0, 10.0])
    scale = rng.choice([1.0, 0.95, 0.9]) if bad else 1.0
    loss = [0.7, 0.8] if bad else [0.85, 0.92]
    a, b = stops[n // 2], stops[n // 2 - 1] if bad else stops[n // 2]
    zone = (min(a[0], b[0]) - 300, min(a[1], b[1]) - 300, max(a[0], b[0]) + 300, max(a[1], b[1]) + 300)
    toml = f"""[flight]
stops = {pts(stops)}
closed = {closed}
cruise_mm_s = {cruise}
accel_mm_s2 = {accel}
hover_s = {hover}
hover_jitter_s = 0.3
wobble_mm = {wobble}
final_hover_s = 2.0
tag_z_mm = 1000.0
[uwb]
anchors = {pts(anchors)}
rate_hz = {uwb_hz}
jitter_s = 0.003
dropout = 0.03
range_sd_mm = {range_sd}
multipath_mm = 100.0
multipath_wavelength_mm = 250.0
anchor_loss_stops = 1
anchor_loss_prob = 0.25
anchor_loss_mean_mm = 250.0
[vo]
rate_hz = {vo_hz}
noise_mm = 1.0
drift_mm_sqrt_s = 1.2
loss_scale = [{loss[0]}, {loss[1]}]
scale = {scale}
reboot_gap_s = 1.0
[vo.loss_zone]
x0 = {zone[0]}
y0 = {zone[1]}
x1 = {zone[2]}
y1 = {zone[3]}
"""
    xs, ys = [p[0] for p in stops], [p[1] for p in stops]
    what = (
        f"{case}, stops over {(max(xs) - min(xs)) / 1000:.0f}×{(max(ys) - min(ys)) / 1000:.0f} m, "
        f"UWB {uwb_hz:.0f} Hz σ {range_sd:.0f} mm, VO {vo_hz:.0f} Hz, {cruise} mm/s, hovers {hover} s"
    )
    return toml, case, what


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("configs", nargs="+", help="spec, method=M, beta=B or a TOML file")
    ap.add_argument("--bin", default="target/release/scfuse")
    ap.add_argument("--per-flight", action="store_true", help="also each flight's stop error")
    args = ap.parse_args()
    binary = os.path.abspath(args.bin)
    with tempfile.TemporaryDirectory(prefix="scfuse-facilities-") as work:
        compare(binary, work, args.configs, args.per_flight)


def compare(binary, work, configs, per_flight=False):
    """Simulates the facilities into `work` and prints the table for `configs`."""

    def run(cmd):
        r = subprocess.run([binary] + cmd, capture_output=True, text=True)
        if r.returncode:
            sys.exit(f"scfuse {' '.join(cmd)}: {r.stderr.strip()}")
        return r.stdout, r.stderr

    def flight(seed):
        d = os.path.join(work, f"f{seed}")
        os.makedirs(d)
        toml, case, _ = scenario(seed)
        with open(os.path.join(d, "scenario-in.toml"), "w") as f:
            f.write(toml)
        run(["simulate", "--scenario", f"{d}/scenario-in.toml", "--case", case, "--seed", str(seed), "--out", d])
        return d

    def score(d, cfg, tag):
        if cfg == "spec":
            extra = []
        elif cfg.startswith("method="):
            extra = ["--method", cfg[7:]]
        elif cfg.startswith("beta="):
            extra = ["--beta-mm", cfg[5:]]
        else:
            extra = ["--config", os.path.abspath(cfg)]
        out = f"{d}/fused-{tag}.csv"
        _, said = run(["fuse"] + extra + ["--plan", f"{d}/plan.csv", "--uwb", f"{d}/uwb.csv", "--vo", f"{d}/vo.csv", "--out", out])
        m = json.loads(run(["eval", "--plan", f"{d}/plan.csv", "--truth", f"{d}/truth.csv", out, "--json"])[0])
        return m["stop_err_mean_mm"], m["rmse_path_mm"], "below the filtered UWB's noise" in said

    with ThreadPoolExecutor(2) as ex:
        dirs = {name: list(ex.map(flight, seeds)) for name, seeds in SETS.items()}
        print("| configuration | set | stop error mean mm | worst flight mm | path RMSE mm | β said below the UWB's noise |")
        print("|---|---|---|---|---|---|")
        flights = {}
        for tag, cfg in enumerate(configs):
            for name, ds in dirs.items():
                res = list(ex.map(lambda d: score(d, cfg, tag), ds))
                stop = [r[0] for r in res]
                for seed, e in zip(SETS[name], stop):
                    flights.setdefault((name, seed), []).append(e)
                path = [r[1] for r in res]
                said = sum(r[2] for r in res)
                print(
                    f"| {cfg} | {name} ({len(ds)} flights) | {statistics.mean(stop):.1f} | "
                    f"{max(stop):.1f} | {statistics.mean(path):.1f} | {said} |"
                )
                sys.stdout.flush()
        if per_flight:
            print()
            print("| set | seed | facility | " + " | ".join(configs) + " |")
            print("|---|---|---|" + "---|" * len(configs))
            for (name, seed), errs in flights.items():
                cells = " | ".join(f"{e:.1f}" for e in errs)
                print(f"| {name} | {seed} | {scenario(seed)[2]} | {cells} |")


if __name__ == "__main__":
    main()
