# Sourced by the scripts in this folder: `here` = the repository root, and build_dir_of ARG = the build directory
# named by ARG (default build), made absolute against the repository root.
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build_dir_of() {
  local d="${1:-build}"
  case "$d" in /*) ;; *) d="$here/$d" ;; esac
  echo "$d"
}
