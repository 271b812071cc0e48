#!/usr/bin/env bash
# Installs the dichflow build tree into a temporary prefix, builds the out-of-tree example plugin against that
# installed tree with find_package(dichflow CONFIG), and runs it in a graph with the installed dichflow.
set -euo pipefail
build_dir="$1"; source_dir="$2"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
cmake --install "$build_dir" --prefix "$work/prefix" > "$work/install.log"
# The installed tree must not reach back into the build tree.
test -x "$work/prefix/bin/dichflow"
test -f "$work/prefix/lib/cmake/dichflow/dichflowConfig.cmake"
test -x "$work/prefix/lib/dichflow/dichflow-plugin-scanner"
# The SDK has the DICH messages and the shipped graphs (issue 14: a new localizer could not be written out of tree).
test -f "$work/prefix/include/dich/messages.hpp"
test -f "$work/prefix/include/dich/pairing.hpp"
test -f "$work/prefix/share/dichflow/graphs/dich/perception.yaml"
# The config file's header names every target the package exports and every function it defines.
config="$work/prefix/lib/cmake/dichflow/dichflowConfig.cmake"
header="$(sed -n '/^@PACKAGE_INIT@\|^####/q;p' "$config")"
for targets in "$work"/prefix/lib/cmake/dichflow/dichflow*Targets.cmake; do
  for t in $(grep -o 'add_library(dichflow::[a-z_]*\|add_executable(dichflow::[a-z_-]*' "$targets" | sed 's/.*(//'); do
    echo "$header" | grep -q "$t " || { echo "$config: its header does not list the exported target $t"; exit 1; }
  done
done
for f in $(grep -o '^function([a-z_]*' "$work/prefix/lib/cmake/dichflow/DichflowPlugin.cmake" | sed 's/function(//'); do
  echo "$header" | grep -q "$f(" || { echo "$config: its header does not list the function $f()"; exit 1; }
done
cmake -S "$source_dir/examples/hello_plugin" -B "$work/hello" -G Ninja -DCMAKE_PREFIX_PATH="$work/prefix" > "$work/configure.log" \
  || { cat "$work/configure.log"; exit 1; }
cmake --build "$work/hello" > "$work/build.log" || { cat "$work/build.log"; exit 1; }
out="$("$work/prefix/bin/dichflow" run "$source_dir/examples/hello_plugin/hello.yaml" --plugin-path "$work/hello/plugins" --set greeting=bonjour)"
echo "$out"
[ "$(echo "$out" | head -1)" = "bonjour #0" ] || { echo "unexpected first line"; exit 1; }
[ "$(echo "$out" | wc -l)" -eq 4 ] || { echo "expected 4 greetings"; exit 1; }
# On a cold plugin types cache the installed engine finds the installed plugin scanner (no build tree involved).
scan_log="$(DICHFLOW_CACHE_DIR="$work/cold-cache" "$work/prefix/bin/dichflow" check "$source_dir/examples/hello_plugin/hello.yaml" \
  --plugin-path "$work/hello/plugins" --log-level debug 2>&1)"
echo "$scan_log" | grep -q "the plugin scanner learnt the types of" || { echo "the installed plugin scanner was not used:"; echo "$scan_log"; exit 1; }
"$work/prefix/bin/dichflow" inspect hello.greeter --plugin-path "$work/hello/plugins" | grep -q "count (int)  default: 3  range: \[1, 1000\]"
# The plugin's tests: its graph test (dichflow_add_graph_test), its GoogleTest tests (GraphHarness), and the DICH
# messages stage in a graph including the shipped dich/perception.yaml. Each must have been built and run.
ctest_log="$(cd "$work/hello" && DICHFLOW_CACHE_DIR="$work/cache" ctest --output-on-failure 2>&1)" || { echo "$ctest_log"; exit 1; }
echo "$ctest_log"
for t in hello_graph HelloPlugin.ListenerReceivesEveryGreeting HelloPlugin.AnInvalidGraphThrowsBeforeAnythingRuns hello_dich_frames hello_dich_graph; do
  echo "$ctest_log" | grep -q " $t \.*\s*Passed" || { echo "test $t did not run and pass"; exit 1; }
done
dich_out="$(DICHFLOW_CACHE_DIR="$work/cache" "$work/prefix/bin/dichflow" run "$source_dir/examples/hello_plugin/hello_dich.yaml" \
  --plugin-path "$work/hello/plugins" --set frames="$work/hello/frames")"
echo "$dich_out" | tail -1
echo "$dich_out" | grep -q "^difference image 0: frames 0-5, 64x48$" || { echo "unexpected DICH output:"; echo "$dich_out"; exit 1; }
echo "install + out-of-tree plugin: ok"
