#!/usr/bin/env bash
# The main job (interim, until the plant, predictor and controller land): play a road bag through
# the real graph (player and recorder as separate ros2 processes over Fast DDS) and record it.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
OUT="$ROOT/results/demo"
rm -rf "$OUT" && mkdir -p "$OUT"
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-$(python -c 'import random; print(random.randint(100, 200))')}
python - "$OUT/road" <<'PY'
import sys; sys.path.insert(0, 'tests')
from synth_bag import write_synthetic_road_bag
print(write_synthetic_road_bag(sys.argv[1], n_steps=120))
PY
ros2 run aux_bringup record --output "$OUT/recorded" --topics route/profile vehicle/state vehicle/external_variables gps/fix &
REC=$!
ros2 run aux_bringup play "$OUT/road" --rate 20 --wait-topics vehicle/state --wait-subscribers 1 --progress
sleep 0.5
kill -INT $REC; wait $REC
echo "recorded bag: $OUT/recorded"
