#!/usr/bin/env bash
# The README's main job, on a machine with no robot and no camera. Until the simulator graphs land this runs
# the example graph; see README.md.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build_dir="${1:-build}"
case "$build_dir" in /*) ;; *) build_dir="$here/$build_dir" ;; esac
"$build_dir/bin/dichflow" run "$here/graphs/examples/hello.yaml" --stats
