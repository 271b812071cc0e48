# Sourced by the scripts in this folder: `here` = the repository root, build_dir_of ARG = the build directory
# named by ARG (default build), made absolute against the repository root, and usage_of SCRIPT.
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build_dir_of() {
  local d="${1:-build}"
  case "$d" in /*) ;; *) d="$here/$d" ;; esac
  echo "$d"
}
# usage_of SCRIPT: print the script's leading comment block (its usage), without the '#'s.
usage_of() {
  awk 'NR > 1 && /^#/ { sub(/^# ?/, ""); print; next } NR > 1 { exit }' "$1"
}
