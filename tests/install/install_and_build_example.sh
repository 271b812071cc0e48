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
# The plugin's own graph test, through dichflow_add_graph_test().
(cd "$work/hello" && ctest --output-on-failure)
echo "install + out-of-tree plugin: ok"
