#!/usr/bin/env bash
# How robust the corridor preset's figures are: graphs/corridor/localize.yaml run with each neighbouring value
# of one constant at a time (beta 28-32, w_r 18-22, w_t 45/55), both start modes, and the two corridor figures
# of docs/accuracy.md per run: per difference image (within the truth ranges) and per query (of 111).
# One figure at one setting can be a coin toss on this data (a pairing a teach image off at a range's edge);
# the worst case over the neighbourhood is what the preset is chosen by.
#
#   scripts/corridor-robustness.sh [build dir=build] [--data DIR] [--out DIR] [--set KEY=VALUE ...]
#     --set   passed to every run, e.g. --set dich/pairing.rate_noise=0.05 to see another preset value
# About 1 minute on 2 cores (22 runs of 2-3 s).
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"

build_arg=""
data="$here/../shared/data"
out="$here/out/corridor-robustness"
sets=()
while [ $# -gt 0 ]; do
  case "$1" in
    --data) data="$2"; shift ;;
    --out) out="$2"; shift ;;
    --set) sets+=(--set "$2"); shift ;;
    -h|--help) usage_of "$0"; exit 0 ;;
    -*) echo "corridor-robustness: unknown option $1" >&2; exit 2 ;;
    *) build_arg="$1" ;;
  esac
  shift
done
dichflow="$(build_dir_of "$build_arg")/bin/dichflow"
[ -x "$dichflow" ] || { echo "corridor-robustness: $dichflow not built" >&2; exit 1; }
corridor="$data/corridor"
[ -d "$corridor/ref" ] || { echo "corridor-robustness: $corridor not found: nothing to measure" >&2; exit 0; }
mkdir -p "$out"

figure() {  # summary.yaml KEY
  awk -v k="$2:" '$1 == k { printf "%.3f", $2 }' "$1"
}

printf "%-10s | %-28s | %-28s\n" "setting" "start_of_route: per J, query" "global_search: per J, query"
worst_sj=1 worst_sq=1 worst_gj=1 worst_gq=1
for kv in "" beta=28 beta=29 beta=31 beta=32 w_r=18 w_r=19 w_r=21 w_r=22 w_t=45 w_t=55; do
  line=""
  for mode in start_of_route global_search; do
    dir="$out/${kv:-preset}/$mode"
    mkdir -p "$(dirname "$dir")"
    extra=()
    [ -z "$kv" ] || extra=(--set "dich/pairing.$kv")
    "$dichflow" run "$here/graphs/corridor/localize.yaml" --set data="$corridor" --set output="$dir" --set initial="$mode" \
      --set report.plots=false --log-level warn "${extra[@]}" "${sets[@]}" > "$dir.log" 2>&1 ||
      { echo "corridor-robustness: ${kv:-preset}/$mode FAILED, see $dir.log" >&2; exit 1; }
    j=$(figure "$dir/summary.yaml" within_frames_fraction)
    q=$(figure "$dir/summary.yaml" query_fraction)
    line="$line | $(printf '%-14s %-13s' "$j" "$q")"
    if [ "$mode" = start_of_route ]; then
      worst_sj=$(awk -v a="$worst_sj" -v b="$j" 'BEGIN { print (b < a ? b : a) }')
      worst_sq=$(awk -v a="$worst_sq" -v b="$q" 'BEGIN { print (b < a ? b : a) }')
    else
      worst_gj=$(awk -v a="$worst_gj" -v b="$j" 'BEGIN { print (b < a ? b : a) }')
      worst_gq=$(awk -v a="$worst_gq" -v b="$q" 'BEGIN { print (b < a ? b : a) }')
    fi
  done
  printf '%-10s%s\n' "${kv:-preset}" "$line"
done
printf '%-10s | %-14s %-13s | %-14s %-13s\n' "worst" "$worst_sj" "$worst_sq" "$worst_gj" "$worst_gq"
