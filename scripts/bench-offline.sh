#!/usr/bin/env bash
# Offline repeat benchmark (docs/performance.md): makes a 1200-frame 640x480 simulated teach/repeat pair once
# (out/bench/, scripts/sim-pair.sh), then times graphs/repeat_offline.yaml on it with /usr/bin/time:
# the first run after clearing the plugin types cache, warm runs, and a run without the teach difference-image
# cache (as for an imported record; the teach graphs write it while recording).
#   scripts/bench-offline.sh [build dir=build] [warm runs=3]
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
build_dir="$(build_dir_of "${1:-}")"
runs="${2:-3}"
dichflow="$build_dir/bin/dichflow"
bench="$here/out/bench"
[ -x /usr/bin/time ] || { echo "bench-offline: needs /usr/bin/time (apt-get install time)" >&2; exit 1; }

bash "$here/scripts/sim-pair.sh" "$dichflow" "$bench"
frames=$(($(wc -l < "$bench/repeat/frames.csv") - 1))
# A private plugin types cache, so that the first run is really a first run and the user's cache is untouched.
export DICHFLOW_CACHE_DIR="$bench/plugin-cache"
rm -rf "$DICHFLOW_CACHE_DIR"

run() {  # label
  local t
  t=$( { /usr/bin/time -f "%e %M" "$dichflow" run "$here/graphs/repeat_offline.yaml" --set teach="$bench/teach" \
          --set repeat="$bench/repeat" --set output="$bench/offline" --log-level warn > /dev/null; } 2>&1 | tail -1)
  read -r secs kb <<< "$t"
  awk -v l="$1" -v s="$secs" -v k="$kb" -v f="$frames" \
    'BEGIN { printf "%-34s %6.2f s  %6.0f frames/s  peak RSS %4.0f MB\n", l, s, f / s, k / 1024 }'
}
echo "== graphs/repeat_offline.yaml, $frames repeat frames ($(nproc) cores, load $(cut -d' ' -f1 /proc/loadavg))"
run "first run (cold plugin cache)"
for i in $(seq "$runs"); do run "warm run $i"; done
rm -rf "$bench/teach/dich-cache"
run "teach record without its cache"
