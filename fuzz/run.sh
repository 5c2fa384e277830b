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
fi
mkdir -p logs
status=0
for t in "${targets[@]}"; do
    mkdir -p "corpus/$t"
    log="logs/$t.log"
    if cargo +nightly fuzz run -O "$t" "corpus/$t" "seeds/$t" -- \
        -runs="$runs" -max_len=8192 -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 >"$log" 2>&1; then
        crashes=0
    else
        crashes=$(find "artifacts/$t" -type f 2>/dev/null | wc -l)
        status=1
    fi
    done_runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' | tail -1)
    echo "$t: ${done_runs:-?} inputs, ${crashes} crashes"
done
exit $status
