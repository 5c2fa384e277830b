#!/usr/bin/env bash
# Runs every fuzz target for RUNS inputs (default 10 million) with a nightly toolchain and
# prints, per target, the inputs run and the crashes found. A crash leaves its input in
# artifacts/NAME/; turn it into a regression test before fixing it.
#   fuzz/run.sh [RUNS] [TARGET...]
set -euo pipefail
cd "$(dirname "$0")"
runs="${1:-10000000}"
shift || true
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
    mapfile -t targets < <(cargo +nightly fuzz list)
    if [ ${#targets[@]} -eq 0 ]; then
        echo "fuzz: \`cargo +nightly fuzz list\` named no target" >&2
        exit 1
    fi
fi
mkdir -p logs
status=0
for t in "${targets[@]}"; do
    mkdir -p "corpus/$t" "artifacts/$t"
    log="logs/$t.log"
    stamp="logs/$t.start"
    touch "$stamp"
    if cargo +nightly fuzz run -O "$t" "corpus/$t" "seeds/$t" -- \
        -runs="$runs" -max_len=8192 -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 >"$log" 2>&1; then
        ok=1
    else
        ok=0
        status=1
    fi
    crashes=$(find "artifacts/$t" -type f -newer "$stamp" | wc -l)
    # A run that crashes (or never builds) prints no final stats: that is not a reason to stop.
    done_runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' | tail -1 || true)
    echo "$t: ${done_runs:-?} inputs, ${crashes} crashes"
    if [ "$ok" -eq 0 ]; then
        # Say why, whatever it was (a crash, a build error, a full disk), not just that it failed.
        echo "$t: failed; the end of $log:"
        tail -n 40 "$log" | sed 's/^/    /'
        find "artifacts/$t" -type f -newer "$stamp" | sed 's/^/    new artifact: /'
    fi
done
exit $status
