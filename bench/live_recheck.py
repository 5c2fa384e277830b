#!/usr/bin/env python3
"""How often a live `"auto"` UWB delay moves where it should not (README, "On the drone").

Simulates 12-minute worst-case flights (examples/lab-12min.toml, alone and with the UWB
of each examples/stress/uwb-*.toml; seeds 1..N), stamps their UWB records late by each
lag, and streams them, merged in stamp order, through `scfuse stream` with
`time.uwb_delay_s = "auto"`. The delay is constant along each flight, so the first
estimate is all a stream should take on: every `uwb delay moved` of a recheck is a false
move. Prints, for each scenario and lag, the streams, the delay estimates they gave
(first and any later), the first estimate's largest error, and the streams that moved.

    cargo build --release
    python3 bench/live_recheck.py [--seeds 6] [--lags 0,0.1,0.2] [--repeat K] [--keep DIR]
        [--bin B]

`--repeat 5` flies the plan's stops five times over: hour-long streams, about 29 rechecks
each.

About 6 s a seed on the 2-core machine of the README (40 s for the default six);
`cargo test` runs the default and checks the README's sentence.
"""
import json
import os
import subprocess
import tempfile
import tomllib

from flight import lag_arguments

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BIN = [os.path.join(ROOT, "target", "release", "scfuse")]
SCENARIOS = ["lab-12min", "uwb-noise-2x", "uwb-10hz", "uwb-7hz"]


def toml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    raise SystemExit(f"cannot write {v!r} as TOML")


def toml_text(table, prefix=""):
    """`table` (as tomllib reads it: tables, arrays of tables, values) as TOML."""
    is_tables = lambda v: isinstance(v, list) and v and isinstance(v[0], dict)
    lines = [f"[{prefix}]"] if prefix else []
    rest = []
    for k, v in table.items():
        key = f"{prefix}.{k}" if prefix else k
        if isinstance(v, dict):
            rest.append(toml_text(v, key))
        elif is_tables(v):
            rest.extend(f"[[{key}]]\n" + toml_text(e) for e in v)
        else:
            lines.append(f"{k} = {toml_value(v)}")
    return "\n".join(lines + rest) + "\n"


def scenario_file(base, name, repeat):
    """The 12-minute flight, its stops flown `repeat` times over, with the stress scenario
    `name`'s keys laid over it."""
    path = os.path.join(base, f"{name}-x{repeat}.toml")
    with open(os.path.join(ROOT, "examples", "lab-12min.toml"), "rb") as f:
        s = tomllib.load(f)
    if name != "lab-12min":
        with open(os.path.join(ROOT, "examples", "stress", f"{name}.toml"), "rb") as f:
            for section, keys in tomllib.load(f).items():
                s.setdefault(section, {}).update(keys)
    s["flight"]["stops"] = s["flight"]["stops"] * repeat
    with open(path, "w") as f:
        f.write(toml_text(s))
    return path


def run(args, **kw):
    r = subprocess.run(BIN + args, capture_output=True, text=True, check=False, **kw)
    if r.returncode != 0:
        raise SystemExit(f"scfuse {args[0]} failed: {r.stderr.strip()}")
    return r


def records(d, lag):
    """The flight in `d` as stream records (CSV), the UWB stamped `lag` s late, in stamp
    order."""
    recs = []
    with open(os.path.join(d, "uwb.csv")) as f:
        f.readline()
        for line in f:
            t, x, y = line.split(",")[:3]
            u = float(t) + lag
            recs.append((u, f"uwb,{u:.6f},{x},{y}"))
    with open(os.path.join(d, "vo.csv")) as f:
        f.readline()
        for line in f:
            t, x, y = line.split(",")[:3]
            recs.append((float(t), f"vo,{t},{x},{y}"))
    recs.sort(key=lambda r: r[0])
    return "".join(r[1] + "\n" for r in recs)


def stream(d, lag, config):
    """The delay estimates (s) of one stream, and whether it moved its delay."""
    r = run(["stream", "--plan", os.path.join(d, "plan.csv"), "--config", config],
            input=records(d, lag))
    estimates, moved = [], False
    for line in r.stdout.splitlines():
        if '"event"' not in line:
            continue
        ev = json.loads(line)
        if ev["event"] == "delay_estimate":
            estimates.append(ev["uwb_delay_s"])
        elif ev["event"] == "warning" and ev["message"].startswith("uwb delay moved"):
            moved = True
    return estimates, moved


def main():
    a = lag_arguments(__doc__, 6, "0,0.1,0.2", extra=[
        ("--repeat", dict(type=int, default=1,
                          help="fly the 12-minute flight's stops this many times over")),
    ])
    if a.bin:
        BIN[0] = a.bin
    base = a.keep or tempfile.mkdtemp(prefix="scfuse-recheck-")
    os.makedirs(base, exist_ok=True)
    config = os.path.join(base, "auto.toml")
    with open(config, "w") as f:
        f.write('[time]\nuwb_delay_s = "auto"\n')
    print(f"{'scenario':<14}{'lag s':>6}{'streams':>8}{'estimates':>10}{'max err s':>10}"
          f"{'moved':>6}")
    total, total_moved = 0, 0
    for name in SCENARIOS:
        scenario = scenario_file(base, name, a.repeat)
        flights = []
        for seed in range(1, a.seeds + 1):
            d = os.path.join(base, f"{name}-x{a.repeat}-{seed}")
            if not os.path.exists(os.path.join(d, "vo.csv")):
                run(["simulate", "--scenario", scenario, "--case", "worst", "--seed",
                     str(seed), "--out", d])
            flights.append(d)
        for lag in a.lags:
            rows = [stream(d, lag, config) for d in flights]
            firsts = [e[0] for e, _ in rows if e]
            err = f"{max(abs(x - lag) for x in firsts):.3f}" if firsts else "-"
            moved = sum(m for _, m in rows)
            total, total_moved = total + len(rows), total_moved + moved
            print(f"{name:<14}{lag:>6.2f}{len(rows):>8}{sum(len(e) for e, _ in rows):>10}"
                  f"{err:>10}{moved:>6}")
    print(f"{total} streams, {total_moved} moved their delay")
    if not a.keep:
        subprocess.run(["rm", "-rf", base], check=False)


if __name__ == "__main__":
    main()
