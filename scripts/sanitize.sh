#!/usr/bin/env bash
# AddressSanitizer + UndefinedBehaviorSanitizer build (DICHFLOW_SANITIZE) of the engine and the plugins the shipped
# graphs need, in a build tree of its own, then the engine, record and dich tests and the shipped graphs on small
# inputs under it. Any sanitizer report fails (ASan aborts on its first error, UBSan with halt_on_error=1, leaks
# are errors). The test suite runs this (test `sanitize_subset`); run it by hand after touching memory handling:
#   scripts/sanitize.sh [build dir=build-asan]
# -O1 -g1: a third of the -O2 compile time, line numbers in the reports.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
build="$(build_dir_of "${1:-build-asan}")"
jobs="${JOBS:-$(nproc)}"
start=$(date +%s)

cmake -S "$here" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -g1" \
  -DDICHFLOW_SANITIZE=ON -DDICHFLOW_BUILD_BENCHMARKS=OFF "-DDICHFLOW_PLUGIN_FILTER=testing|record|dich|io|sim" > /dev/null
# Only what the chosen tests and graphs use (their plugin dependencies come with them).
cmake --build "$build" -j "$jobs" --target dichflow dichflow-plugin-scanner engine_tests record_core_tests \
  record_stage_tests dich_algo_tests dich_stage_tests offline_repeat_tests > "$build/sanitize-build.log" 2>&1 ||
  { tail -50 "$build/sanitize-build.log" >&2; echo "sanitize: build failed ($build/sanitize-build.log)" >&2; exit 1; }
built=$(date +%s)

export ASAN_OPTIONS="detect_leaks=1:abort_on_error=0:detect_stack_use_after_return=1:check_initialization_order=1:strict_init_order=1"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1:suppressions=$here/tests/sanitize/ubsan.supp"
export LSAN_OPTIONS="suppressions=$here/tests/sanitize/lsan.supp"   # glibc's dlerror buffer only (see the file)
export DICHFLOW_CACHE_DIR="$build/test-plugin-cache"
# ASan and UBSan at -O1 run the tests 2-4x slower, and the suite runs this beside other tests: wall-clock bounds
# in the tests are multiplied by this (dichflow::testing::time_scale()).
export DICHFLOW_TEST_TIME_SCALE="${DICHFLOW_TEST_TIME_SCALE:-4}"

# Labels: the tests not built here (io, sim, cli, ...) are placeholders without labels, so they are not selected.
# The corridor tests run the real data set (../shared/data, when present) for accuracy: over 300 s each under
# ASan, and nothing in them that the synthetic dich tests do not already take through the same code.
# Left out as well: tests whose wall-clock bounds do not hold under ASan on a loaded machine (pacing, drain and
# auxiliary-source timing: 2-4x over), and the two plugin-scanner tests of a plugin that crashes in its static
# initialiser (ASan catches the signal and exits 1 instead of dying by it, which is what they check).
# StuckStageHitsDrainTimeoutAndRunReturns found a use-after-free here (fixed); run it by hand after executor changes.
skip='^Corridor(Graph)?[.]|^Executor[.](RecordedPacingFollowsStamps|StuckStageHitsDrainTimeoutAndRunReturns)$'
skip+='|^Stop[.]AuxiliarySourcesEndWhenTheMainOnesHaveEnded$|^PluginScanner[.](PluginThatCrashesWhileLoadingDoesNotCrashTheEngine|FullLoadSurvivesAPluginThatCrashesWhileLoading)$'
ctest --test-dir "$build" -L 'engine|record|dich' -E "$skip" --output-on-failure -j "$jobs" --timeout 900

# The shipped graphs on small inputs (the teach and offline repeat graphs also run inside offline_repeat_tests).
dichflow="$build/bin/dichflow"
work="$build/sanitize-work"
rm -rf "$work" && mkdir -p "$work"
for g in $(cd "$here" && find graphs examples -name '*.yaml' | sort); do
  case "$g" in
    graphs/dich/perception.yaml) continue ;;  # a subgraph: checked through the graphs that include it
  esac
  # check = load, plugins, resolve; graphs whose plugins are not in this build (tfrog, teleop, ...) are skipped.
  # Variables without a default get a placeholder (as in the cli test EveryShippedGraphChecks).
  sets=()
  if ! out=$("$dichflow" check "$here/$g" 2>&1); then
    for v in $(grep -o "variable '[^']*' has no value" <<< "$out" | cut -d"'" -f2 | sort -u); do sets+=(--set "$v=placeholder"); done
  fi
  if out=$("$dichflow" check "$here/$g" "${sets[@]}" 2>&1); then
    echo "sanitize: check $g ok"
  elif grep -q "unknown stage type\|unknown resource type" <<< "$out" && ! grep -q "Sanitizer" <<< "$out"; then
    echo "sanitize: check $g skipped (needs a plugin not in this build)"
  else
    echo "$out" >&2
    echo "sanitize: check $g failed" >&2
    exit 1
  fi
done
run() { echo "sanitize: run $*"; "$dichflow" run "$@" > "$work/last.log" 2>&1 || { cat "$work/last.log" >&2; exit 1; }; }
small=(--set camera_width=160 --set camera_height=120)
run "$here/graphs/examples/hello.yaml"
run "$here/graphs/sim/teach.yaml" "${small[@]}" --set record="$work/teach" --set 'route=1.5,0; 4.5,0'
run "$here/graphs/sim/teach.yaml" "${small[@]}" --set record="$work/repeat" --set 'route=1.5,0.05; 4.5,0.05' --set seed=3
run "$here/graphs/repeat_offline.yaml" --set teach="$work/teach" --set repeat="$work/repeat" --set output="$work/offline"
run "$here/graphs/tools/export_video.yaml" --set input="$work/teach" --set output="$work/teach.avi"
run "$here/graphs/tools/import_video.yaml" --set input="$work/teach.avi" --set output="$work/imported"
# Videos straight in (the MJPEG AVI reader, libjpeg to luminance, the video teach cache): cold, then warm.
# The cold pass runs without LeakSanitizer (ASan and UBSan stay on): computing a teach memory on the TBB workers
# made LSan's own tracer crash at exit, every time, while it walked a worker's dynamic TLS (glibc 2.36, GCC 12's
# libsanitizer: "Tracer caught signal 11" on a DTLS range of 32 GB) -- a fault of the tool, not a leak report. The
# warm pass, like every other run here, is leak-checked. To be looked into: which dlopen'ed module's TLS it is.
for pass in cold warm; do
  saved_asan="$ASAN_OPTIONS"
  if [ "$pass" = cold ]; then export ASAN_OPTIONS="$ASAN_OPTIONS:detect_leaks=0"; fi
  run "$here/graphs/repeat_offline.yaml" --set teach="$work/teach.avi" --set repeat="$work/teach.avi" --set output="$work/offline-video" \
    --set teach_cache_dir="$work/video-cache"
  export ASAN_OPTIONS="$saved_asan"
done
end=$(date +%s)
echo "sanitize: clean (build $((built - start)) s, tests and graphs $((end - built)) s)"
