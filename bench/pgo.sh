#!/usr/bin/env bash
# A profile-guided (PGO) build of scfuse for deployments that want the last 10 % of speed.
#
#   bench/pgo.sh            # builds target/pgo/release/scfuse, checks it, times it
#
# 1. Builds an instrumented binary (target/pgo-gen).
# 2. Trains it on a simulated 12-minute flight (examples/lab-12min.toml): `fuse` with every
#    method, and a one-trial `demo` without figures.
# 3. Merges the profiles with `llvm-profdata` (rustup's llvm-tools component, added if
#    missing, or $LLVM_PROFDATA) and builds target/pgo/release/scfuse with them.
# 4. Checks that the PGO binary writes the same fused CSV and stops CSV as the plain
#    release build, byte for byte, for every method: PGO moves code, never the arithmetic.
# 5. Times both binaries on the 12-minute flight, in turns (this machine's speed drifts),
#    and prints their medians.
#
# The profile is made from the checked-out code each time, so it is never stale. Takes
# about five minutes on a 2-core machine (two release builds).
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TERM_COLOR=never

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

profdata=${LLVM_PROFDATA:-}
if [[ -z "$profdata" ]]; then
    sysroot=$(rustc --print sysroot)
    host=$(rustc -vV | sed -n 's/^host: //p')
    profdata="$sysroot/lib/rustlib/$host/bin/llvm-profdata"
    if [[ ! -x "$profdata" ]]; then
        rustup component add llvm-tools
    fi
fi
[[ -x "$profdata" ]] || { echo "pgo: no llvm-profdata at $profdata" >&2; exit 1; }

echo "pgo: plain release build"
cargo build --release --quiet
plain=target/release/scfuse

echo "pgo: instrumented build (target/pgo-gen)"
RUSTFLAGS="-Cprofile-generate=$work/raw" cargo build --release --quiet --target-dir target/pgo-gen
gen=target/pgo-gen/release/scfuse

methods="self-corrective hybrid fusion-avg fusion-direct vo uwb ctra-uwb"
"$plain" simulate --scenario examples/lab-12min.toml --out "$work/f" >/dev/null 2>&1
f="$work/f"
fuse() { # binary method out-prefix
    "$1" fuse --plan "$f/plan.csv" --uwb "$f/uwb.csv" --vo "$f/vo.csv" --method "$2" \
        --out "$3.csv" --stops "$3.stops.csv" 2>/dev/null
}
echo "pgo: training"
for round in 1 2 3; do
    for m in $methods; do fuse "$gen" "$m" "$work/train"; done
done
"$gen" demo --out "$work/demo" --trials 1 --no-figures >/dev/null 2>&1
"$profdata" merge -o "$work/scfuse.profdata" "$work"/raw/*.profraw

echo "pgo: optimised build (target/pgo)"
RUSTFLAGS="-Cprofile-use=$work/scfuse.profdata" cargo build --release --quiet --target-dir target/pgo
pgo=target/pgo/release/scfuse

for m in $methods; do
    fuse "$plain" "$m" "$work/plain"
    fuse "$pgo" "$m" "$work/pgo"
    cmp -s "$work/plain.csv" "$work/pgo.csv" && cmp -s "$work/plain.stops.csv" "$work/pgo.stops.csv" || {
        echo "pgo: $m: the PGO binary's output differs from the release build's" >&2
        exit 1
    }
done
echo "pgo: every method's fused and stops CSV are identical to the release build's"

python3 - "$plain" "$pgo" "$f" <<'EOF'
import statistics, subprocess, sys, time
plain, pgo, f = sys.argv[1:]
args = ["fuse", "--plan", f"{f}/plan.csv", "--uwb", f"{f}/uwb.csv", "--vo", f"{f}/vo.csv"]
times = {plain: [], pgo: []}
for _ in range(25):
    for b in (plain, pgo):
        t0 = time.perf_counter()
        subprocess.run([b] + args + ["--out", f"{f}/timed.csv"], check=True)
        times[b].append(time.perf_counter() - t0)
for name, b in (("release", plain), ("PGO", pgo)):
    v = sorted(times[b])
    print(f"pgo: {name:7} fuse (self-corrective, 12-minute flight): median "
          f"{1000 * statistics.median(v):.1f} ms, best {1000 * v[0]:.1f} ms over 25 runs in turns")
EOF
echo "pgo: $pgo"
