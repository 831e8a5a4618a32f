#!/usr/bin/env bash
# Regenerate every bundled road bag under bags/ (the one command for it; run after a physics change).
# Each bag: `ros2 run aux_truck make_road_bag` on the bundled route, 20 degC ambient, 1 s step (the
# parameters bags/README.md documents). Run from the repository top after `source ./env.sh`.
set -euo pipefail
cd "$(dirname "$0")/.."
ROUTES=(koblenz_trier sodertalje_gothenburg sodertalje_norrkoping vecto_long_haul vecto339_long_haul
        vecto_regional_delivery vecto_urban_delivery)
for route in "${ROUTES[@]}"; do
  echo "[make_bags] $route"
  ros2 run aux_truck make_road_bag --route "$route" --output "bags/$route" --ambient-temp-degc 20.0 --dt-s 1.0 \
    --overwrite
done
echo "[make_bags] done: ${#ROUTES[@]} bags under bags/"
