#!/usr/bin/env bash
# Latency of the controller cycle, fill and solve apart, over 100 000 cycles of one of the example's
# scenarios (default teleoperation):   bash bench/latency.sh [CYCLES] [SCENARIO]
#
# Runs target/release/osa-vf-example (built here) with --cycles N --json, reads the per-cycle CSV log it
# writes (columns cycle,t,status,iterations,step_us,fill_us,solve_us,...) and prints p50, p99, p99.9 and max
# of
#   fill_us   Command::fill_time: state checks, counting pass, every fixture's update_data and row checks;
#   solve_us  Command::solve_time: the optimizer's solve (0 on a cycle that failed before solving);
#   step_us   the wall time of Controller::step around both (fill + solve + turning the solution into x),
# then the worst iteration count (active-set changes in one solve), the worst-case bound the iteration limit
# gives (Settings::max_iterations, read from crates/nmr-control-optimizer/src/settings.rs: a solve makes at
# most that many changes, each one O(n^2) factor update plus a pricing pass) and the measured cost per
# iteration (solve_us / iterations over the cycles with at least one change; it includes the solve's fixed
# cost and any preemption, so it over-estimates an iteration; and the marginal cost: the solve's time above
# the median solve without a change, per change). The machine's load average is printed with it.
# Output: a table on stdout and bench/out/latency/latency.json (also the run's CSV and summary.json there).
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(dirname "$HERE")"
CYCLES="${1:-100000}"
SCENARIO="${2:-teleoperation}"
OUT="$HERE/out/latency"
mkdir -p "$OUT"
cd "$ROOT"
cargo build --release -p osa-vf-example >&2
LOAD_BEFORE="$(cut -d' ' -f1-3 /proc/loadavg)"
target/release/osa-vf-example --scenario "$SCENARIO" --cycles "$CYCLES" --json --quiet --out "$OUT" > "$OUT/summary.json" || true
LOAD_AFTER="$(cut -d' ' -f1-3 /proc/loadavg)"
python3 - "$OUT/$SCENARIO.csv" "$OUT/summary.json" "$ROOT/crates/nmr-control-optimizer/src/settings.rs" \
    "$LOAD_BEFORE" "$LOAD_AFTER" "$OUT/latency.json" <<'PY'
import csv, json, re, sys
csv_path, _, settings_rs, load_before, load_after, out_path = sys.argv[1:]
rows = list(csv.DictReader(open(csv_path)))
n = len(rows)
def col(name):
    return [float(r[name]) for r in rows]
def pct(sorted_v, p):
    return sorted_v[min(len(sorted_v) - 1, int(p * len(sorted_v)))]
it = [int(r["iterations"]) for r in rows]
st = {}
for r in rows:
    st[r["status"]] = st.get(r["status"], 0) + 1
m = re.search(r"max_iterations:\s*(\d+)", open(settings_rs).read())
max_iterations = int(m.group(1)) if m else 1000
out = {"scenario": csv_path.rsplit("/", 1)[-1][:-4], "cycles": n, "load_before": load_before,
       "load_after": load_after}
print(f"{out['scenario']}: {n} cycles, load average {load_before} (before) / {load_after} (after)")
print(f"{'us':<6} {'p50':>9} {'p99':>9} {'p99.9':>9} {'max':>11}")
for name in ("fill", "solve", "step"):
    v = sorted(col(name + "_us"))
    q = {"p50": pct(v, 0.5), "p99": pct(v, 0.99), "p999": pct(v, 0.999), "max": v[-1]}
    for k, x in q.items():
        out[f"{name}_us_{k}"] = x
    print(f"{name:<6} {q['p50']:>9.2f} {q['p99']:>9.2f} {q['p999']:>9.2f} {q['max']:>11.2f}")
worst = max(range(n), key=lambda i: it[i])
changed = [i for i in range(n) if it[i] > 0]
solve = col("solve_us")
per_it = sorted(solve[i] / it[i] for i in changed)
out.update({"iterations_worst": it[worst], "iterations_worst_cycle": worst,
            "iterations_mean": sum(it) / n, "cycles_with_changes": len(changed),
            "max_iterations": max_iterations, "statuses": st})
print(f"iterations: worst {it[worst]} (cycle {worst}), mean {out['iterations_mean']:.3f}, "
      f"{len(changed)} cycles with any active-set change; statuses {st}")
print(f"bound: Settings::max_iterations = {max_iterations}: a solve makes at most {max_iterations} "
      f"active-set changes (adds or drops), each one O(n^2) factor update plus a pricing pass over the rows")
if per_it:
    out.update({"solve_us_per_iteration_p50": pct(per_it, 0.5), "solve_us_per_iteration_p99": pct(per_it, 0.99),
                "solve_us_per_iteration_max": per_it[-1]})
    print(f"per iteration (solve_us / iterations over those {len(changed)} cycles, fixed cost of the solve "
          f"included): p50 {pct(per_it, 0.5):.2f} us, p99 {pct(per_it, 0.99):.2f} us, max {per_it[-1]:.2f} us; "
          f"{max_iterations} x p99 = {max_iterations * pct(per_it, 0.99) / 1000:.2f} ms, "
          f"{max_iterations} x max = {max_iterations * per_it[-1] / 1000:.1f} ms "
          f"(over-estimates: the fixed cost, and in the max any preemption, are counted in every iteration)")
    still = sorted(solve[i] for i in range(n) if it[i] == 0 and rows[i]["status"] == "OK")
    if still:
        base = pct(still, 0.5)
        extra = sorted((solve[i] - base) / it[i] for i in changed)
        out["solve_us_per_iteration_marginal_p50"] = pct(extra, 0.5)
        print(f"marginal cost per iteration ((solve_us - {base:.2f} us, the median solve with no change) / "
              f"iterations): p50 {pct(extra, 0.5):.2f} us, max {extra[-1]:.2f} us over {len(extra)} cycles")
else:
    print("per iteration: not measured (no cycle changed the active set)")
json.dump(out, open(out_path, "w"), indent=1)
print(json.dumps(out))
PY
