#!/usr/bin/env bash
# The extremis experiments of docs/extremis.md (thesis 5.3), end to end: contrast reduction c and occlusion
# width w swept over a simulated route and over the real corridor data, each sweep writing table.csv and the
# error-vs-variation plots (thesis Figs 5.25, 5.31) into out/extremis/<set>-<experiment>/.
#   scripts/extremis.sh [build dir=build] [shared data dir=../shared/data]
# The simulated pair is made once (scripts/sim-pair.sh, out/extremis/sim-pair/); the corridor images are
# imported as records once (out/extremis/corridor-records/). Without the shared data only the simulated sweeps run.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
build_dir="$(build_dir_of "${1:-}")"
data="${2:-$here/../shared/data}"
dichflow="$build_dir/bin/dichflow"
sweep="$build_dir/bin/dichflow-sweep"
out="$here/out/extremis"
values="0,0.1,0.2,0.3,0.4,0.5,0.6,0.7,0.8,0.9"

# The repeat drives the teach line (darker, other sensor noise): its true pairing and shift are exact.
pair="$out/sim-pair"
bash "$here/scripts/sim-pair.sh" "$dichflow" "$pair" "1.5,0; 13.5,0"
sim=(--set teach="$pair/teach" --set repeat="$pair/repeat" --set ground_truth="$pair/gt.csv")
plots=(--plot pairing_mae --plot pairing_fraction --plot shift_mae --plot shift_fraction)
echo "== simulated route, contrast"
"$sweep" "$here/graphs/extremis/contrast.yaml" --vary c=$values "${plots[@]}" \
  -o "$out/sim-contrast" --title "simulated corridor: contrast reduction" "${sim[@]}"
echo "== simulated route, occlusion"
"$sweep" "$here/graphs/extremis/occlusion.yaml" --vary w=$values "${plots[@]}" \
  -o "$out/sim-occlusion" --title "simulated corridor: occlusion" "${sim[@]}"

# The benchmark pair: the repeat 0.15 m beside the teach line after a steer-out manoeuvre (pairing truth only:
# its heading-only shift truth leaves out the parallax of the offset).
bash "$here/scripts/sim-pair.sh" "$dichflow" "$here/out/bench"
offset=(--set teach="$here/out/bench/teach" --set repeat="$here/out/bench/repeat" --set ground_truth="$here/out/bench/gt.csv")
echo "== simulated route 0.15 m beside, contrast"
"$sweep" "$here/graphs/extremis/contrast.yaml" --vary c=$values --plot pairing_mae --plot pairing_fraction \
  -o "$out/sim-offset-contrast" --title "simulated corridor, 0.15 m beside: contrast reduction" "${offset[@]}"
echo "== simulated route 0.15 m beside, occlusion"
"$sweep" "$here/graphs/extremis/occlusion.yaml" --vary w=$values --plot pairing_mae --plot pairing_fraction \
  -o "$out/sim-offset-occlusion" --title "simulated corridor, 0.15 m beside: occlusion" "${offset[@]}"

corridor="$data/corridor"
if [ ! -d "$corridor/ref" ]; then
  echo "extremis: $corridor not found: corridor sweeps skipped" >&2
  exit 0
fi
records="$out/corridor-records"
for run in ref query; do
  [ -e "$records/$run/record.yaml" ] || "$dichflow" run "$here/graphs/tools/import_images.yaml" \
    --set input="$corridor/$run" --set output="$records/$run" --set fps=1 --set overwrite=true --log-level warn
done
# The corridor preset (graphs/corridor/localize.yaml, docs/dich.md): tau 1, beta 30, all aROIs, row-normalised.
real=(--set teach="$records/ref" --set repeat="$records/query" --set ground_truth="$corridor/ground_truth.csv"
      --set tau=1 --set beta=30 --set max_arois=0 --set aroi_cutoff=0 --set normalise_rows=true
      --set slope_min=0.75 --set slope_max=1.33)
echo "== corridor, contrast"
"$sweep" "$here/graphs/extremis/contrast.yaml" --vary c=$values --plot pairing_fraction \
  -o "$out/corridor-contrast" --title "corridor: contrast reduction" "${real[@]}"
echo "== corridor, occlusion"
"$sweep" "$here/graphs/extremis/occlusion.yaml" --vary w=$values --plot pairing_fraction \
  -o "$out/corridor-occlusion" --title "corridor: occlusion" "${real[@]}"
