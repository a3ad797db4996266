#!/usr/bin/env bash
# Latency of the whole controller cycle (fill + solve) over 100 000 cycles of the example's teleoperation
# scenario:   bash bench/latency.sh [CYCLES] [SCENARIO]
#
# Runs target/release/osa-vf-example (built here) with --cycles N --json, reads the per-cycle CSV log it
# writes (columns cycle,t,status,iterations,step_us,...; step_us is the time of Controller::step: every
# fixture's fill plus the solve) and prints p50, p99, p99.9 and max of the cycle and the worst iteration count.
# The example does not time fill and solve apart; for the solve alone see the warm sequence of
# bench/compare.sh (rust-sequence's p50/p99/p99.9/max).
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(dirname "$HERE")"
CYCLES="${1:-100000}"
SCENARIO="${2:-teleoperation}"
OUT="$HERE/out/latency"
mkdir -p "$OUT"
cd "$ROOT"
cargo build --release -p osa-vf-example >&2
target/release/osa-vf-example --scenario "$SCENARIO" --cycles "$CYCLES" --json --quiet --out "$OUT" > "$OUT/summary.json" || true
python3 - "$OUT/$SCENARIO.csv" "$OUT/summary.json" <<'PY'
import csv, json, sys
rows = list(csv.DictReader(open(sys.argv[1])))
t = sorted(float(r["step_us"]) for r in rows)
it = [int(r["iterations"]) for r in rows]
st = {}
for r in rows:
    st[r["status"]] = st.get(r["status"], 0) + 1
def pct(p):
    return t[min(len(t) - 1, int(p * len(t)))]
worst = max(range(len(it)), key=lambda i: it[i])
out = {"scenario": sys.argv[1].rsplit("/", 1)[-1][:-4], "cycles": len(t), "cycle_us_p50": pct(0.5),
       "cycle_us_p99": pct(0.99), "cycle_us_p999": pct(0.999), "cycle_us_max": t[-1],
       "iterations_worst": it[worst], "iterations_worst_cycle": worst,
       "iterations_mean": sum(it) / len(it), "statuses": st}
print(json.dumps(out))
PY
