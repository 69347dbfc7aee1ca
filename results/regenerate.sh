#!/usr/bin/env bash
# Regenerates the example results and their figures:
#   bash results/regenerate.sh [OUT_DIR]        (default: results/)
# About three hours on 2 cores in all. QUICK=1 skips the long runs (the
# shooting comparison, about a minute; the thesis sweep under our limits and
# under the thesis' own, about 5 and 30 min; its requirement curves, a few
# minutes; the dispersions of the baselines, about 20 min; the robust
# requirements and the thesis grid under dispersions, about 1 h) and keeps
# the rest (a few minutes). A requirement run with undecided points exits 2
# and is kept. COMPARE_GRID=1 also runs both methods over the thesis grid
# (about an hour on 2 cores; not shipped).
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
"$TOUCHDOWN" solve problems/shuttle_wind_shear.json --out "$out/shuttle_wind_shear.json"
"$TOUCHDOWN" plot "$out/shuttle_wind_shear.json" --out "$out/figures"
# The HL-20 lifting body: its two solves (infeasible sequential, feasible
# merged) and what the merged plan allows (about 20 s each).
for p in sequential merged; do
  "$TOUCHDOWN" solve "problems/hl20_$p.json" --out "$out/hl20_$p.json"
  "$TOUCHDOWN" plot "$out/hl20_$p.json" --out "$out/figures"
done
"$TOUCHDOWN" requirement problems/hl20_merged.json --minimize wing_area_m2 --range 10,60 \
  --out "$out/hl20_merged_wing_area_m2.json"
"$TOUCHDOWN" requirement problems/hl20_merged.json --maximize mass_kg --range 3000,30000 \
  --out "$out/hl20_merged_mass_kg.json"
"$TOUCHDOWN" plot "$out/hl20_merged_wing_area_m2.json" "$out/hl20_merged_mass_kg.json" --out "$out/figures"
# The HL-20 merged at 9 to 14 t, its six results files shipped (about 35 s).
"$TOUCHDOWN" sweep problems/sweep_hl20_mass.json --out "$out/sweep_hl20_mass" --jobs 2
if [[ -z "${QUICK:-}" ]]; then
  "$TOUCHDOWN" compare problems/shuttle_sequential.json --out "$out/compare_shuttle_sequential"
  "$TOUCHDOWN" plot "$out/compare_shuttle_sequential/comparison.json" \
    "$out/compare_shuttle_sequential/shooting.json" --out "$out/figures"
  "$TOUCHDOWN" sweep problems/sweep_thesis.json --out "$out/sweep_thesis" --jobs 2
  # The same grid under the thesis' own constraint set (docs/thesis.md;
  # about 1.5 h: one case alone takes nearly an hour).
  "$TOUCHDOWN" sweep problems/sweep_thesis_rules.json --out "$out/sweep_thesis_rules" --jobs 2
  "$TOUCHDOWN" plot "$out/sweep_thesis_rules/summary.json"  # into sweep_thesis_rules/figures
  "$TOUCHDOWN" report "$out/sweep_thesis_rules"
  # The wing requirement curves, one XLD group per core (a few minutes).
  req="requirement problems/sweep_thesis.json --minimize wing_area_m2 --range 25,300"
  "$TOUCHDOWN" $req --at xld=1 --out "$out/sweep_thesis_wing_area_m2_xld1.json" &
  "$TOUCHDOWN" $req --at xld=1.5,2 --out "$out/sweep_thesis_wing_area_m2_xld1.5-2.json" || true
  wait || true
  # The band of lift factors that land with a 200 m^2 wing, one edge per core.
  xreq="requirement problems/sweep_thesis.json --range 0.5,3 --at wing_area_m2=200"
  "$TOUCHDOWN" $xreq --minimize xld --out "$out/sweep_thesis_xld_min_s200.json" &
  "$TOUCHDOWN" $xreq --maximize xld --out "$out/sweep_thesis_xld_max_s200.json" || true
  wait || true
  # The baselines under the default dispersions: 10 000 flights each
  # (about 9 min each on 2 cores), their plans and figures.
  mkdir -p "$out/dispersions"
  for p in merged sequential; do
    rm -f "$out/dispersions/shuttle_${p}_fly.json"
    "$TOUCHDOWN" dispersions "problems/shuttle_$p.json" --samples 10000 --jobs 2 \
      --out "$out/dispersions/shuttle_${p}_fly.json" --figures "$out/dispersions/figures"
  done
  "$TOUCHDOWN" sweep problems/sweep_wind.json --out "$out/sweep_wind" --jobs 2
  "$TOUCHDOWN" plot "$out/sweep_wind/summary.json"  # into sweep_wind/figures
  "$TOUCHDOWN" plot "$out/sweep_thesis/summary.json" "$out"/sweep_thesis_wing_area_m2_xld1.json \
    "$out"/sweep_thesis_wing_area_m2_xld1.5-2.json "$out"/sweep_thesis_xld_*.json --out "$out/figures"
  "$TOUCHDOWN" report "$out/sweep_thesis" "$out"/sweep_thesis_wing_area_m2_xld1.json \
    "$out"/sweep_thesis_wing_area_m2_xld1.5-2.json "$out"/sweep_thesis_xld_*.json
  # Under dispersions: the robust wing at P = 0.99, one lift factor per
  # shard (about 21 min on 2 cores), the robust wing at P = 0.5 at XLD 1,
  # and the thesis grid with each case flown 500 times.
  rreq="requirement problems/sweep_thesis.json --minimize wing_area_m2 --range 25,500 --probability 0.99 --samples 1000 --jobs 1"
  for k in 1 2 3; do
    rm -f "$out/robust_shard$k.json"
    "$TOUCHDOWN" $rreq --shard "$k/3" --out "$out/robust_shard$k.json" &
  done
  wait
  rm -f "$out/sweep_thesis_wing_area_m2_p0.99.json"
  "$TOUCHDOWN" $rreq --merge "$out"/robust_shard{1,2,3}.json --out "$out/sweep_thesis_wing_area_m2_p0.99.json"
  rm -f "$out"/robust_shard{1,2,3}.json
  rm -f "$out/sweep_thesis_wing_area_m2_xld1_p0.5.json"
  "$TOUCHDOWN" requirement problems/sweep_thesis.json --minimize wing_area_m2 --range 25,500 \
    --probability 0.5 --samples 200 --at xld=1 --out "$out/sweep_thesis_wing_area_m2_xld1_p0.5.json"
  "$TOUCHDOWN" sweep problems/sweep_thesis_dispersions.json --out "$out/sweep_thesis_dispersions" --jobs 2
  "$TOUCHDOWN" plot "$out/sweep_thesis_dispersions/summary.json" "$out/sweep_thesis_wing_area_m2_p0.99.json" \
    "$out/sweep_thesis_wing_area_m2_xld1_p0.5.json"  # the probability map into sweep_thesis_dispersions/figures
  "$TOUCHDOWN" plot "$out/sweep_thesis_wing_area_m2_p0.99.json" "$out/sweep_thesis_wing_area_m2_xld1_p0.5.json" \
    --out "$out/figures"
  "$TOUCHDOWN" report "$out/sweep_thesis_dispersions" "$out/sweep_thesis_wing_area_m2_p0.99.json" \
    "$out/sweep_thesis_wing_area_m2_xld1_p0.5.json"
fi
if [[ -n "${COMPARE_GRID:-}" ]]; then
  "$TOUCHDOWN" compare problems/sweep_thesis.json --out "$out/compare_sweep_thesis" --jobs 2 || true
  "$TOUCHDOWN" plot "$out/compare_sweep_thesis/comparison.json" --out "$out/compare_sweep_thesis/figures"
fi
echo "results and figures in $out"
