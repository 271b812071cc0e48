#!/usr/bin/env bash
# A simulated teach/repeat pair of records for offline experiments (used by bench-offline.sh and extremis.sh):
# about 1200 frames each, 640x480, 60 deg field of view, Table 5.1 rates, made once with graphs/sim/teach.yaml
# along a 12 m corridor.
#   teach:  route 1.5,0 -> 13.5,0
#   repeat: REPEAT_ROUTE at 80 % light, another noise seed. The default, 1.5,0.15 -> 13.5,0.1, starts on the
#           teach line and steers out to 0.15 m beside it, yawing up to 9 degrees in its first 2 m.
# Also writes gt.csv (scripts/sim-ground-truth.sh): for every 5th repeat frame the nearest teach frame along the
# corridor and the heading shift, exact only for a repeat on the teach line.
#   scripts/sim-pair.sh DICHFLOW_BINARY OUTPUT_DIR [REPEAT_ROUTE]
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
dichflow="$1"
dir="$2"
repeat_route="${3:-1.5,0.15; 13.5,0.1}"
if [ ! -e "$dir/teach/record.yaml" ] || [ ! -e "$dir/repeat/record.yaml" ]; then
  echo "== making the simulated records in $dir (once)"
  "$dichflow" run "$here/graphs/sim/teach.yaml" --set record="$dir/teach" --set overwrite=true \
    --set route="1.5,0; 13.5,0" --log-level warn
  "$dichflow" run "$here/graphs/sim/teach.yaml" --set record="$dir/repeat" --set overwrite=true \
    --set route="$repeat_route" --set light=0.8 --set seed=5 --log-level warn
fi
if [ ! -e "$dir/gt.csv" ]; then
  bash "$here/scripts/sim-ground-truth.sh" "$dir/teach-path.csv" "$dir/repeat-path.csv" > "$dir/gt.csv.tmp"
  mv "$dir/gt.csv.tmp" "$dir/gt.csv"
fi
