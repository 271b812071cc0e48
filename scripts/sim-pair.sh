#!/usr/bin/env bash
# A simulated teach/repeat pair of records for offline experiments (used by bench-offline.sh and extremis.sh):
# about 1200 frames each, 640x480, 60 deg field of view, Table 5.1 rates, made once with graphs/sim/teach.yaml
# along a 12 m corridor.
#   teach:  route 1.5,0 -> 13.5,0
#   repeat: REPEAT_ROUTE at 80 % light, another noise seed. The default, 1.5,0.15 -> 13.5,0.1, starts on the
#           teach line and steers out to 0.15 m beside it, yawing up to 9 degrees in its first 2 m.
# Also writes gt.csv in the ground-truth tool's format: for every 5th repeat frame, the teach frame whose true
# position along the corridor (x) is nearest (both runs' true paths are written beside their records), and the
# shift the heading difference makes (f tan(repeat heading - teach heading), camera px). That shift is exact
# only for a repeat on the teach line: a lateral offset adds parallax that it leaves out.
#   scripts/sim-pair.sh DICHFLOW_BINARY OUTPUT_DIR [REPEAT_ROUTE]
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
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
  # path CSVs: frame,stamp,x,y,theta (header first). f = 320 / tan(30 deg): 640 px wide, 60 deg field of view.
  awk -F, 'FNR == 1 { next }
           NR == FNR { tf[n] = $1; tx[n] = $3; tt[n] = $5; n++; next }
           (FNR - 2) % 5 == 0 {
             best = 0
             for (k = 1; k < n; k++) if ((tx[k] - $3) ^ 2 < (tx[best] - $3) ^ 2) best = k
             d = $5 - tt[best]
             printf "%s,%s,%.3f,640\n", tf[best], $1, 554.2563 * sin(d) / cos(d)
           }
           BEGIN { n = 0; print "teach_frame,repeat_frame,shift_px,image_width" }' \
      "$dir/teach-path.csv" "$dir/repeat-path.csv" > "$dir/gt.csv.tmp"
  mv "$dir/gt.csv.tmp" "$dir/gt.csv"
fi
