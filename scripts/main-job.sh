#!/usr/bin/env bash
# The README's main job, on a machine with no robot and no camera: a simulated teach run along a corridor,
# then the "converge" repeat (start 0.4 m to the side, 10 degrees off) closing the loop through DICH and
# steering. The simulated graphs are their own files (graphs/sim/): nothing here falls back from a robot.
#   scripts/main-job.sh [build dir=build] [output dir=out/main-job]
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
build_dir="$(build_dir_of "${1:-}")"
out="${2:-$here/out/main-job}"
mkdir -p "$out"
out="$(cd "$out" && pwd)"
dichflow="$build_dir/bin/dichflow"

echo "== 1/2 simulated teach run -> $out/teach"
"$dichflow" run "$here/graphs/sim/teach.yaml" --set record="$out/teach" --set overwrite=true
echo "== 2/2 simulated repeat, converge scenario -> $out/converge"
"$dichflow" run "$here/graphs/sim/repeat_online.yaml" --set teach="$out/teach" --set output="$out/converge" --stats

echo
echo "Main job done. Outputs:"
echo "  teach record:        $out/teach (and its true path $out/teach-path.csv)"
for f in path.png lateral_error.png similarity_map.png shift_map.png summary.yaml estimates.csv evaluation.csv; do
  [ -e "$out/converge/$f" ] && echo "  $(printf '%-20s' "$f") $out/converge/$f"
done
for f in navigation.yaml; do
  [ -e "$out/converge/$f" ] && echo "  $(printf '%-20s' "$f") $out/converge/$f"
done
exit 0
