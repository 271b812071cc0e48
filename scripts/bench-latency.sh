#!/usr/bin/env bash
# Camera -> motor latency of the online repeat network (docs/performance.md, "Online repeat latency"):
# graphs/bench/online_latency.yaml on the simulated 1200-frame teach/repeat pair (scripts/sim-pair.sh, made once in
# out/bench/), replayed at 30 fps into the perception, steering and tfrog.drive on the stand-in libypspur, with the
# recorder and the report beside them. Run after run, one summary line each: the drive's end-to-end latency
# (p50, p99, max; source emit -> motor command), frames, frames dropped by the newest-frame queue, and the load
# average (1 min) before and after the run.
#   --load N   N busy processes beside each run (CPU spinners at normal priority, as a build or a browser loads
#              the machine), started before the run and stopped after it
#   --runs R   runs (default 3)
#   --build D  build directory (default build)
#   --coordinator PREFIX  a real ypspur-coordinator (PREFIX/bin/ypspur-coordinator and PREFIX/lib/libypspur.so, e.g.
#              the one the `real` tests build: ~/.cache/dichflow/ypspur-1.23.4/ypspur-*), started --without-device
#              (a simulated robot) on a message-queue key of its own for the runs and stopped after them
# Other arguments go to `dichflow run`: `--set control_path=false` (the control path on the TBB workers with the rest, as before it
# had threads of its own) or `--set control_nice=0` (its own threads, not raised) to compare.
#   scripts/bench-latency.sh [--load N] [--runs R] [--build DIR] [--coordinator PREFIX] [dichflow run arguments...]
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
load=0
runs=3
build=""
coordinator_prefix=""
extra=()
while [ $# -gt 0 ]; do
  case "$1" in
    --load) load="${2:?--load needs a number of busy processes, e.g. 2}"; shift 2 ;;
    --load=*) load="${1#--load=}"; shift ;;
    --runs) runs="${2:?--runs needs a number, e.g. 3}"; shift 2 ;;
    --runs=*) runs="${1#--runs=}"; shift ;;
    --build) build="${2:?--build needs a directory}"; shift 2 ;;
    --coordinator) coordinator_prefix="${2:?--coordinator needs the YP-Spur install prefix}"; shift 2 ;;
    -h|--help) sed -n '2,19p' "${BASH_SOURCE[0]}"; exit 0 ;;
    *) extra+=("$1"); shift ;;
  esac
done
[[ "$load" =~ ^[0-9]+$ ]] || { echo "bench-latency: --load must be a number of busy processes (0, 1, 2, ...), not '$load'" >&2; exit 2; }
[[ "$runs" =~ ^[1-9][0-9]*$ ]] || { echo "bench-latency: --runs must be a positive number, not '$runs'" >&2; exit 2; }
build_dir="$(build_dir_of "$build")"
dichflow="$build_dir/bin/dichflow"
library="$build_dir/ypspur-standin/libypspur.so"
for f in "$dichflow" "$library"; do
  [ -e "$f" ] || { echo "bench-latency: $f is missing: build first (ninja -C $build_dir)" >&2; exit 1; }
done
if [ -n "$coordinator_prefix" ]; then
  for f in "$coordinator_prefix/bin/ypspur-coordinator" "$coordinator_prefix/lib/libypspur.so"; do
    [ -e "$f" ] || { echo "bench-latency: --coordinator $coordinator_prefix: $f is missing" >&2; exit 1; }
  done
  library="$coordinator_prefix/lib/libypspur.so"
fi
bench="$here/out/bench"
bash "$here/scripts/sim-pair.sh" "$dichflow" "$bench"
out="$(mktemp -d)"

spinners=()
stop_spinners() {
  local pid
  for pid in "${spinners[@]}"; do kill "$pid" 2> /dev/null || true; done
  for pid in "${spinners[@]}"; do wait "$pid" 2> /dev/null || true; done
  spinners=()
}
coordinator=""
stop_coordinator() {
  [ -n "$coordinator" ] || return 0
  kill -INT "$coordinator" 2> /dev/null || true
  wait "$coordinator" 2> /dev/null || true
  coordinator=""
}
trap 'stop_spinners; stop_coordinator; rm -rf "$out"' EXIT
trap 'exit 130' INT TERM

loadavg() { cut -d' ' -f1 /proc/loadavg; }
if [ -n "$coordinator_prefix" ]; then
  # A simulated robot with perfect tracking (the `real` tests' parameters), on a key no queue uses yet.
  printf '%s\n' "VERSION 4" "COUNT_REV 2000" "VOLT 24" "CYCLE 0.001" "GEAR 20" "MOTOR_R 1.0" "MOTOR_TC 0.03" \
    "MOTOR_VC 300" "TORQUE_FINENESS 0.0001" "TORQUE_MAX 2.0" "TORQUE_LIMIT 2.0" "RADIUS 0.08" "TREAD 0.32" \
    "CONTROL_CYCLE 0.005" "MAX_VEL 1.0" "MAX_W 3.0" "MAX_ACC_V 1.0" "MAX_ACC_W 3.0" "MAX_CENTRI_ACC 2.0" "L_C1 0.01" \
    "L_K1 400" "L_K2 200" "L_K3 100" "L_DIST 0.5" "GAIN_KP 30" "GAIN_KI 300" "INTEGRAL_MAX 0.05" "MASS 20" \
    "MOMENT_INERTIA 0.5" "MOTOR_M_INERTIA 0.00001" "TIRE_M_INERTIA 0.001" > "$out/robot.param"
  key=$((30000 + $$ % 10000))
  while ipcs -q | grep -qi "0x$(printf %08x "$key") "; do key=$((key + 1)); done
  "$coordinator_prefix/bin/ypspur-coordinator" --without-device -p "$out/robot.param" --msq-key "$key" > "$out/coordinator.log" 2>&1 &
  coordinator=$!
  for ((i = 0; i < 50; i++)); do ipcs -q | grep -qi "0x$(printf %08x "$key") " && break; sleep 0.1; done
  ipcs -q | grep -qi "0x$(printf %08x "$key") " ||
    { cat "$out/coordinator.log" >&2; echo "bench-latency: ypspur-coordinator did not start (its output above)" >&2; exit 1; }
  extra+=(--set msq_key="$key")
  echo "== ypspur-coordinator --without-device (pid $coordinator, message-queue key $key)"
fi
cpu="$(sed -n 's/^model name[[:space:]]*: //p' /proc/cpuinfo | head -1)"
echo "== $(nproc) cores ($cpu), $(uptime | sed 's/^ *//'), $load busy processes beside each run, $runs runs"
p99s=()
for ((run = 1; run <= runs; run++)); do
  for ((i = 0; i < load; i++)); do
    bash -c 'while :; do :; done' &
    spinners+=("$!")
  done
  [ "$load" -eq 0 ] || sleep 2  # let the spinners take their share before the first frame
  before="$(loadavg)"
  if ! "$dichflow" run "$here/graphs/bench/online_latency.yaml" --set teach="$bench/teach" --set repeat="$bench/repeat" \
      --set record="$out/record" --set output="$out/report" --set ypspur_library="$library" --stats --log-level warn \
      "${extra[@]}" > "$out/stdout" 2> "$out/stderr"; then
    stop_spinners
    tail -20 "$out/stderr" >&2
    echo "bench-latency: run $run failed (its stderr above)" >&2
    exit 1
  fi
  after="$(loadavg)"
  stop_spinners
  # The drive's row of the end-to-end latency table: sink frames mean p50 p99 max; the newest-frame queue's drops.
  read -r frames p50 p99 max < <(awk '/^end-to-end latency/ { t = 1; next } t && $1 == "drive" { print $2, $4, $5, $6; exit }' "$out/stderr")
  dropped="$(awk '$1 == "camera.image" && $3 == "dich/difference.image" { print $6; exit }' "$out/stderr")"
  [ -n "${p99:-}" ] || { cat "$out/stderr" >&2; echo "bench-latency: no latency row for 'drive' in --stats" >&2; exit 1; }
  p99s+=("$p99")
  echo "run $run/$runs, load $load: p50 $p50 ms, p99 $p99 ms, max $max ms, $frames frames, ${dropped:-?} dropped, load average $before -> $after"
done
sorted="$(printf '%s\n' "${p99s[@]}" | sort -g)"
echo "== p99 $(head -1 <<< "$sorted")-$(tail -1 <<< "$sorted") ms over $runs runs with $load busy processes; $(uptime | sed 's/^ *//')"
