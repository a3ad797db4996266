#!/usr/bin/env bash
# The side-by-side comparison, one command on a fresh machine:
#
#     bash bench/compare.sh            # full run (about 5-10 minutes on 2 cores, most of it building)
#     bash bench/compare.sh --quick    # fewer repetitions and a 1000-step sequence (a smoke test)
#
# 1. creates bench/.venv (git-ignored) and installs the Python solvers of bench/requirements.txt from PyPI;
# 2. builds target/release/nmr-solve and bench/rust-sequence (its own crate, not a workspace member);
# 3. writes the families of upstream cisst's speed table (s7_*) (bench/gen_problems.py -> bench/problems/) and the 10 000-step warm-start
#    sequence of a simulated Panda (bench/gen_sequence.py -> bench/out/sequence.jsonl, kept while unchanged);
# 4. bench/compare.py: every solver in its own process on the same files, the agreement check, one table
#    (stdout and bench/out/table.md; every number in bench/out/results.json).
#
# Problems: the development set ../shared/problems (or ../../shared/problems, or $NMR_PROBLEMS_DIR) by family.
# Needs python3 (3.9+) with venv, cargo, and PyPI + crates.io access for the first run.
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(dirname "$HERE")"
cd "$ROOT"
VENV="$HERE/.venv"
PY="$VENV/bin/python"

echo "== Python environment ($VENV)" >&2
if [ ! -x "$PY" ]; then
    python3 -m venv "$VENV"
fi
if ! "$PY" -c "import numpy, scipy, daqp, quadprog, proxsuite, osqp, clarabel" 2>/dev/null; then
    "$PY" -m pip install --quiet --upgrade pip
    "$PY" -m pip install --quiet -r "$HERE/requirements.txt"
fi

echo "== building nmr-solve and rust-sequence (release)" >&2
cargo build --release -p nmr-solve >&2
cargo build --release --manifest-path "$HERE/rust-sequence/Cargo.toml" --target-dir "$ROOT/target" >&2

echo "== problems" >&2
python3 "$HERE/gen_problems.py" "$HERE/problems" >&2
mkdir -p "$HERE/out"
SEQ="$HERE/out/sequence.jsonl"
STAMP="$HERE/out/sequence.stamp"
WANT="$(cat "$HERE/gen_sequence.py" "$HERE/arm.py" | sha256sum | cut -c1-16)"
if [ ! -s "$SEQ" ] || [ "$(cat "$STAMP" 2>/dev/null)" != "$WANT" ]; then
    python3 "$HERE/gen_sequence.py" "$SEQ" --steps 10000 >&2
    echo "$WANT" > "$STAMP"
fi

echo "== comparing" >&2
"$PY" "$HERE/compare.py" "$@"
