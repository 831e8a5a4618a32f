#!/usr/bin/env bash
# The main job: the bundled koblenz_trier road bag through the real graph (plant, predictor,
# controller, player and recorder as separate ros2 processes over Fast DDS, lockstep), once with
# the energy-optimal controller and once with the traditional truck; the rule-based controller in
# one process (run_route: the same plant and controller code without DDS), then the report.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BAG=${DEMO_BAG:-$ROOT/bags/koblenz_trier}
OUT=${DEMO_OUT:-$ROOT/results/demo}
PREDICTOR=${DEMO_PREDICTOR:-oracle}
rm -rf "$OUT" && mkdir -p "$OUT"
echo "[demo] road bag: $BAG"
for controller in optimal traditional; do
  echo "[demo] running the graph with the $controller controller ($PREDICTOR prediction)"
  ros2 run aux_bringup run_graph --bag "$BAG" --controller "$controller" --predictor "$PREDICTOR" \
    --output "$OUT" --json "$OUT/${controller}.json" > /dev/null
done
echo "[demo] running the rule_based controller in one process (run_route)"
ros2 run aux_bringup run_route --bag "$BAG" --controller rule_based --output "$OUT/rule_based_inprocess" \
  --json "$OUT/rule_based.json" --no-figure
echo
ros2 run aux_bringup report --results "$OUT" --output "$OUT/report"
echo
echo "[demo] results bags: $OUT/optimal_$PREDICTOR $OUT/traditional_$PREDICTOR $OUT/rule_based_inprocess"
echo "[demo] summaries:    $OUT/optimal.json $OUT/traditional.json $OUT/rule_based.json"
echo "[demo]               $OUT/report/summary.md $OUT/report/summary.json"
