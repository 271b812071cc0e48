#!/usr/bin/env bash
# Localization accuracy matrix (docs/accuracy.md): data sets x variants x start modes, scored by dich.report in
# camera units (pairing error in teach camera frames, fraction within +-5 frames, shift error in camera px,
# time to first localization, time to recover).
#
#   scripts/accuracy.sh [build dir=build] [options]
#     --docs               also write docs/accuracy.md (the table between its markers) and docs/images/accuracy-*.png
#     --save-baseline      write this run's figures as docs/accuracy-baseline.csv (the "today" column)
#     --label NAME         name of this run's column (default: current <git short hash>)
#     --column NAME=CSV    another results file shown as a column (repeatable), e.g. a preset's run
#     --set KEY=VALUE      passed to every localization run (repeatable), e.g. --set dich/pairing.lambda=0.98
#     --preset NAME        also run the matrix with the dich stages' `preset: NAME` (e.g. thesis: Table 5.1
#                          behaviour) and show it as a column; skipped with a message when the stages lack it
#     --data DIR           shared data (default ../shared/data); absent sets are skipped with a message
#     --only REGEX         run only the cases whose "dataset/variant" matches
#     --combos             also the combined variants (e.g. 0.5x+shift-10: several changes at once, as a real
#                          repeat has them), on the dashcam and the simulator; they count in the targets table
#     --out DIR            work directory (default out/accuracy)
#
# Quick use (for whoever changes the localization): build dichflow + plugins, then
#   scripts/accuracy.sh build                 # 3-6 min on 2 cores; table in out/accuracy/accuracy.md
#   scripts/accuracy.sh build --docs          # the same, and update docs/accuracy.md beside today's column
# results.csv in the work directory has one row per case; each case's dich.report output (summary.yaml,
# evaluation.csv) is in <out>/runs/<pass>/<dataset>/<variant>/<mode>/. Derived pairs (<out>/<dataset>/<variant>/)
# are made once and reused.
#
# Data: the dashcam drive (real, exact derived truth), the simulated corridor (derived from its teach record, and
# two repeats driven in the simulator: the teach's speed, and 0.2 vs 0.3 m/s), the real corridor pair (ranges).
# Writes only into the work directory, and into docs/ when asked.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"

build_arg=""
docs=false
save_baseline=false
label=""
columns=()
sets=()
presets=()
data="$here/../shared/data"
only=""
combos=false
out="$here/out/accuracy"
while [ $# -gt 0 ]; do
  case "$1" in
    --docs) docs=true ;;
    --save-baseline) save_baseline=true ;;
    --label) label="$2"; shift ;;
    --column) columns+=(--column "$2"); shift ;;
    --set) sets+=(--set "$2"); shift ;;
    --preset) presets+=("$2"); shift ;;
    --data) data="$2"; shift ;;
    --only) only="$2"; shift ;;
    --combos) combos=true ;;
    --out) out="$2"; shift ;;
    -h|--help) usage_of "$0"; exit 0 ;;
    -*) echo "accuracy: unknown option $1" >&2; exit 2 ;;
    *) build_arg="$1" ;;
  esac
  shift
done
build_dir="$(build_dir_of "$build_arg")"
dichflow="$build_dir/bin/dichflow"
report="$build_dir/bin/dichflow-accuracy-report"
for b in "$dichflow" "$report"; do
  [ -x "$b" ] || { echo "accuracy: $b not built (cmake --build $build_dir --target dichflow dichflow-accuracy-report and the plugins)" >&2; exit 1; }
done
case "$out" in /*) ;; *) out="$PWD/$out" ;; esac
mkdir -p "$out"
commit="$(git -C "$here" rev-parse --short HEAD 2>/dev/null || echo unknown)"
[ -n "$label" ] || label="current ($commit)"
modes=(start_of_route global_search)

# Figures taken from each summary.yaml, in this order (docs/accuracy.md "Metrics" defines them).
keys=(repeat_images localized with_truth within_frames_fraction pairing_error_frames_mae pairing_error_frames_max
      shift_error_px_mae shift_error_px_max first_localized first_within recover_episodes recover_max unrecovered
      query_rows query_fraction pairing_fraction pairing_mae shift_mae)

# A localization run that fails (a crash in new code) is reported, left empty in the table, and makes the
# script exit 1 at the end, after the tables: one bad case does not hide the others.
failures=0
summary_row() {  # dataset variant mode amplitude summary.yaml
  local row="$1,$2,$3,$4" k v
  for k in "${keys[@]}"; do
    v=$(awk -v k="$k" -F': ' '$1 == k { print $2; exit }' "$5" 2>/dev/null || true)
    row="$row,$v"
  done
  echo "$row" >> "$results.tmp"
}

wanted() { [ -z "$only" ] || [[ "$1" =~ $only ]]; }

# localize DATASET VARIANT AMPLITUDE TEACH REPEAT GT: both start modes through graphs/repeat_offline.yaml (its
# defaults: what the robot runs), with this pass's overrides (run_sets) into this pass's directory (runs).
localize() {
  local dataset="$1" variant="$2" amp="$3" teach="$4" repeat="$5" gt="$6" mode dir
  for mode in "${modes[@]}"; do
    dir="$runs/$dataset/$variant/$mode"
    mkdir -p "$(dirname "$dir")"
    "$dichflow" run "$here/graphs/repeat_offline.yaml" --set teach="$teach" --set repeat="$repeat" --set ground_truth="$gt" \
      --set output="$dir" --set initial="$mode" --set report.plots=false --log-level warn "${run_sets[@]}" > "$dir.log" 2>&1 ||
      { echo "accuracy: $dataset/$variant/$mode FAILED, see $dir.log" >&2; tail -3 "$dir.log" >&2; failures=$((failures + 1)); rm -f "$dir/summary.yaml"; }
    summary_row "$dataset" "$variant" "$mode" "$amp" "$dir/summary.yaml"
  done
}

# The variants of a derived data set, as extremis.derive parameters. L = teach frames of the source at base
# step 2 (route length), W = output image width (camera px). Lengths scale with the route, not with results.
variants=(constant 0.5x 1.5x 2x ramp ramp-down stop-and-go weaving shift occlusion-0.6 contrast-0.8 brightness-0.7 part-way shift-10 shift-15 weaving-8)
# Combined variants (--combos): the parts' parameters together ('+' joins variant names of the list above or the
# two below). None of them is in the targets of issue 11; they show what several changes at once do.
combo_variants=(0.5x+shift-10 2x+weaving-8 stop-and-go+occlusion-0.6 ramp+contrast-0.8 1.5x+part-way+brightness-0.7
                0.5x+shift-minus-10+occlusion-0.4 2x+shift-15 ramp-down+shift-10+part-way weaving+occlusion-0.6+contrast-0.8
                occlusion-0.6+contrast-0.8)
$combos && variants+=("${combo_variants[@]}")
variant_args() {  # name L W -> "--set k=v ..." ; also sets $amplitude (a combination: its parts' together)
  local L="$2" W="$3" part args=""
  amplitude=0
  if [[ "$1" == *+* ]]; then
    local parts a=0
    IFS=+ read -ra parts <<< "$1"
    for part in "${parts[@]}"; do
      args="$args $(variant_args "$part" "$L" "$W")"
      variant_args "$part" "$L" "$W" > /dev/null  # again in this shell, for $amplitude
      if [ "$amplitude" -gt "$a" ]; then a=$amplitude; fi
    done
    amplitude=$a
    echo "${args# }"
    return
  fi
  case "$1" in
    constant) echo "--set speed=1" ;;
    0.5x) echo "--set speed=0.5" ;;
    1.5x) echo "--set speed=1.5" ;;
    2x) echo "--set speed=2" ;;
    ramp) echo "--set speed=0.5..2:$((L / 2)),2" ;;                      # 0.5x -> 2x over half the route's frames
    ramp-down) echo "--set speed=2..0.5:$((L / 4)),0.5" ;;               # 2x -> 0.5x, then on at 0.5x
    stop-and-go) echo "--set speed=1:$((L / 4)),0:60,cycle" ;;          # drive a quarter of the route, stand 2 s (60 frames)
    weaving) amplitude=$(( (W * 4 + 50) / 100 )); echo "--set weave_amplitude=$amplitude --set weave_period=200" ;;  # +-4 % of the width
    shift) echo "--set shift=$(( (W * 5 + 50) / 100 ))" ;;                # 5 % of the width, content to the right
    occlusion-0.6) echo "--set w=0.6" ;;
    contrast-0.8) echo "--set c=0.8" ;;
    brightness-0.7) echo "--set gain=0.7" ;;
    part-way) echo "--set start=$((L / 3))" ;;                           # the repeat starts a third along the route
    shift-10) echo "--set shift=$(( (W * 10 + 50) / 100 ))" ;;
    shift-15) echo "--set shift=$(( (W * 15 + 50) / 100 ))" ;;
    weaving-8) amplitude=$(( (W * 8 + 50) / 100 )); echo "--set weave_amplitude=$amplitude --set weave_period=200" ;;
    shift-minus-10) echo "--set shift=-$(( (W * 10 + 50) / 100 ))" ;;  # content to the left
    occlusion-0.4) echo "--set w=0.4" ;;
    *) echo "accuracy: unknown variant $1" >&2; exit 2 ;;
  esac
}

# derived DATASET SOURCE DOWNSCALE: every variant from one drive (graphs/tools/derive_repeat.yaml). A probe run
# derives the teach alone, for the route length L (teach frames) and the image width W.
derived() {
  local dataset="$1" source="$2" downscale="$3" probe="$out/$1/.probe" L W v dir args
  mkdir -p "$out/$dataset"
  "$dichflow" run "$here/graphs/tools/derive_repeat.yaml" --set source="$source" --set output="$probe" \
    --set downscale="$downscale" --set repeat.max_frames=1 --log-level warn > "$probe.log" 2>&1 ||
    { echo "accuracy: cannot derive from $source, see $probe.log" >&2; tail -5 "$probe.log" >&2; exit 1; }
  L=$(( $(wc -l < "$probe/teach/frames.csv") - 1 ))
  W=$(awk -F, 'NR == 2 { print $4 }' "$probe/gt.csv")
  for v in "${variants[@]}"; do
    wanted "$dataset/$v" || continue
    dir="$out/$dataset/$v"
    args=$(variant_args "$v" "$L" "$W")
    variant_args "$v" "$L" "$W" > /dev/null  # again in this shell, for $amplitude
    # Made once: the parameters are stored beside the pair, and a change makes it again.
    if [ "$(cat "$dir/derive.args" 2>/dev/null)" != "$source $downscale $args" ] || [ ! -e "$dir/repeat/record.yaml" ]; then
      mkdir -p "$dir"
      # shellcheck disable=SC2086
      "$dichflow" run "$here/graphs/tools/derive_repeat.yaml" --set source="$source" --set output="$dir" \
        --set downscale="$downscale" $args --log-level warn > "$dir/derive.log" 2>&1 ||
        { echo "accuracy: deriving $dataset/$v failed, see $dir/derive.log" >&2; tail -5 "$dir/derive.log" >&2; exit 1; }
      echo "$source $downscale $args" > "$dir/derive.args"
    fi
    echo "== $dataset/$v ($(( $(wc -l < "$dir/gt.csv") - 1 )) repeat frames, teach $L frames, ${W} px wide)"
    localize "$dataset" "$v" "$amplitude" "$dir/teach" "$dir/repeat" "$dir/gt.csv"
  done
}

# One pass of the matrix: run_matrix RUNS_DIR RESULTS_CSV [--set ...]. The derived pairs and simulated records
# are made once in the work directory and shared by every pass.
run_matrix() {
# Locals are seen by the functions called from here (bash scopes dynamically); the caller's $results stays.
local runs="$1" results="$2"
shift 2
local run_sets=("${sets[@]}" "$@")
local start_time=$SECONDS
echo "dataset,variant,mode,shift_amplitude_px,$(IFS=,; echo "${keys[*]}")" > "$results.tmp"

# 1. The dashcam drive: real camera content (960x540 at 25 fps), a 720 px window downscaled 2x -> 360x270.
dashcam="$data/dashcam/solidWhiteRight.mp4"
if [ -r "$dashcam" ]; then
  derived dashcam "$dashcam" 2
else
  echo "accuracy: $dashcam not found: dashcam cases skipped" >&2
fi

# 2. The simulated corridor: a 1200-frame teach drive (scripts/sim-pair.sh, repeat driven on the teach line at
# 80 % light), the variants derived from its teach record (480 px window downscaled 2x -> 240x240), and repeats
# driven at other speeds than the teach's 0.3 m/s. The simulator's truth: the nearest teach frame along the
# corridor and the heading shift (exact on the teach line).
sim_cases=(sim-driven/driven-0.2mps sim-driven/driven-0.45mps sim-driven/driven-0.3mps)
for v in "${variants[@]}"; do sim_cases+=("sim/$v"); done
sim_wanted=false
for c in "${sim_cases[@]}"; do wanted "$c" && sim_wanted=true; done
if $sim_wanted && [ ! -e "$build_dir/plugins/dichflow_sim.so" ]; then
  echo "accuracy: the sim plugin is not built ($build_dir/plugins/dichflow_sim.so): simulator cases skipped" >&2
  sim_wanted=false
fi
if $sim_wanted; then
  pair="$out/sim-records"
  bash "$here/scripts/sim-pair.sh" "$dichflow" "$pair" "1.5,0; 13.5,0"
  derived sim "$pair/teach" 2
  for v in 0.2 0.45; do
    name="driven-${v}mps"
    wanted "sim-driven/$name" || continue
    rec="$pair/repeat-$v"
    if [ ! -e "$rec/record.yaml" ]; then
      "$dichflow" run "$here/graphs/sim/teach.yaml" --set record="$rec" --set overwrite=true --set route="1.5,0; 13.5,0" \
        --set v="$v" --set light=0.8 --set seed=5 --set frames=4000 --log-level warn
      bash "$here/scripts/sim-ground-truth.sh" "$pair/teach-path.csv" "$rec-path.csv" > "$rec-gt.csv"
    fi
    echo "== sim-driven/$name (teach 0.3 m/s)"
    localize sim-driven "$name" 0 "$pair/teach" "$rec" "$rec-gt.csv"
  done
  if wanted "sim-driven/driven-0.3mps"; then
    echo "== sim-driven/driven-0.3mps (the teach's speed, 80 % light)"
    localize sim-driven driven-0.3mps 0 "$pair/teach" "$pair/repeat" "$pair/gt.csv"
  fi
fi

# 3. The real corridor pair (VPR-Bench "Corridor", 111 + 111 frames, ground-truth ranges) with its preset
# (graphs/corridor/localize.yaml). Frame counting: query_index = 0-based image position = camera frame.
corridor="$data/corridor"
if [ -d "$corridor/ref" ] && wanted "corridor"; then
  echo "== corridor/real-pair"
  for mode in "${modes[@]}"; do
    dir="$runs/corridor/real-pair/$mode"
    mkdir -p "$(dirname "$dir")"
    "$dichflow" run "$here/graphs/corridor/localize.yaml" --set data="$corridor" --set output="$dir" --set initial="$mode" \
      --set report.plots=false --log-level warn "${run_sets[@]}" > "$dir.log" 2>&1 ||
      { echo "accuracy: corridor/$mode FAILED, see $dir.log" >&2; tail -3 "$dir.log" >&2; failures=$((failures + 1)); rm -f "$dir/summary.yaml"; }
    summary_row corridor real-pair "$mode" 0 "$dir/summary.yaml"
  done
elif [ ! -d "$corridor/ref" ]; then
  echo "accuracy: $corridor not found: corridor cases skipped" >&2
fi

mv "$results.tmp" "$results"
echo "accuracy: $(( $(wc -l < "$results") - 1 )) cases in $((SECONDS - start_time)) s -> $results"
}

results="$out/results.csv"
run_matrix "$out/runs/default" "$results"
preset_columns=()
for p in "${presets[@]}"; do
  # grep without -q reads all of inspect's output: -q would stop early and fail the pipe (pipefail).
  if ! "$dichflow" inspect dich.pairing 2>/dev/null | grep "^ *preset " > /dev/null ||
     ! "$dichflow" inspect dich.shift 2>/dev/null | grep "^ *preset " > /dev/null; then
    echo "accuracy: the dich stages of this build have no 'preset' parameter: preset $p skipped" >&2
    continue
  fi
  echo "== preset $p"
  # The difference stage has a preset since the contrast match (issue 11); older builds' have none.
  preset_sets=(--set dich/pairing.preset="$p" --set dich/shift.preset="$p")
  if "$dichflow" inspect dich.difference_image 2>/dev/null | grep "^ *preset " > /dev/null; then
    preset_sets+=(--set dich/difference.preset="$p")
  fi
  run_matrix "$out/runs/preset-$p" "$out/results-preset-$p.csv" "${preset_sets[@]}"
  preset_columns+=(--column "preset $p ($commit)=$out/results-preset-$p.csv")
done

baseline="$here/docs/accuracy-baseline.csv"
if $save_baseline; then
  { echo "# $label: scripts/accuracy.sh figures (docs/accuracy.md); written by --save-baseline"; cat "$results"; } > "$baseline"
  echo "accuracy: baseline written to $baseline"
fi
# Today's figures first (the reference every change is held against), then this run, then any others.
shown=()
$save_baseline || [ ! -e "$baseline" ] || shown=(--column "$(sed -n '1s/^# \([^:]*\):.*/\1/p' "$baseline")=$baseline")
shown+=(--column "$label=$results" "${preset_columns[@]}" "${columns[@]}")
"$report" "${shown[@]}" --markdown "$out/accuracy.md" --images "$out/images"
echo "accuracy: table in $out/accuracy.md"
if $docs; then
  "$report" "${shown[@]}" --markdown "$here/docs/accuracy.md" --images "$here/docs/images" --image-link images
  echo "accuracy: docs/accuracy.md and docs/images/accuracy-*.png updated"
fi
if [ "$failures" -gt 0 ]; then
  echo "accuracy: $failures localization run(s) FAILED (empty in the table)" >&2
  exit 1
fi
