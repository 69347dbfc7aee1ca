#!/usr/bin/env bash
# Regenerates the example results and their figures:
#   bash results/regenerate.sh [OUT_DIR]        (default: results/)
# QUICK=1 skips the long runs (the thesis sweep, about 1.5 h on 2 cores,
# and the shooting comparison, a few minutes) and keeps the rest.
# TOUCHDOWN=path/to/binary uses that binary instead of building one.
# BENCH=1 first runs the benchmark into results/bench.json (a few minutes;
# its times mean something only on an otherwise idle machine).
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-results}"
if [[ -z "${TOUCHDOWN:-}" ]]; then
  cargo build --release --quiet
  TOUCHDOWN=./target/release/touchdown
fi
mkdir -p "$out/figures"
if [[ -n "${BENCH:-}" ]]; then
  "$TOUCHDOWN" bench --out "$out/bench.json"
fi
for p in descent landing sequential merged; do
  "$TOUCHDOWN" solve "problems/shuttle_$p.json" --out "$out/shuttle_$p.json"
  "$TOUCHDOWN" plot "$out/shuttle_$p.json" --out "$out/figures"
done
if [[ -z "${QUICK:-}" ]]; then
  "$TOUCHDOWN" compare problems/shuttle_sequential.json --out "$out/compare_shuttle_sequential"
  "$TOUCHDOWN" plot "$out/compare_shuttle_sequential/comparison.json" \
    "$out/compare_shuttle_sequential/shooting.json" --out "$out/figures"
  "$TOUCHDOWN" sweep problems/sweep_thesis.json --out "$out/sweep_thesis" --jobs 2
  "$TOUCHDOWN" plot "$out/sweep_thesis/summary.json" --out "$out/figures"
fi
echo "results and figures in $out"
