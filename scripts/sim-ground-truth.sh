#!/usr/bin/env bash
# Ground truth for a simulated teach/repeat pair, in the ground-truth tool's format, from the true paths that
# graphs/sim/teach.yaml writes beside each record (<record>-path.csv: frame,stamp,x,y,theta):
# for every STEP-th repeat frame, the teach frame whose true position along the corridor (x) is nearest, and the
# shift the heading difference makes, f tan(repeat heading - teach heading) in camera px. That shift is exact
# only for a repeat on the teach line: a lateral offset adds parallax that it leaves out.
#   scripts/sim-ground-truth.sh TEACH_PATH_CSV REPEAT_PATH_CSV [STEP=5] [WIDTH=640] [FOV_DEG=60] > gt.csv
set -euo pipefail
[ $# -ge 2 ] || { sed -n 2,8p "$0" >&2; exit 2; }
awk -F, -v step="${3:-5}" -v width="${4:-640}" -v fov="${5:-60}" '
  BEGIN { n = 0; f = 0.5 * width / (sin(fov * 3.14159265358979 / 360) / cos(fov * 3.14159265358979 / 360))
          print "teach_frame,repeat_frame,shift_px,image_width" }
  FNR == 1 { next }
  NR == FNR { tf[n] = $1; tx[n] = $3; tt[n] = $5; n++; next }
  (FNR - 2) % step == 0 {
    best = 0
    for (k = 1; k < n; k++) if ((tx[k] - $3) ^ 2 < (tx[best] - $3) ^ 2) best = k
    d = $5 - tt[best]
    printf "%s,%s,%.3f,%d\n", tf[best], $1, f * sin(d) / cos(d), width
  }' "$1" "$2"
