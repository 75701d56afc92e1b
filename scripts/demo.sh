#!/usr/bin/env bash
# The main job: install and build (scripts/setup.sh), then segment the genus-4 fertility model
# with the height function and write the report, labels, colored PLY and picture to out/demo.
#
#   bash scripts/demo.sh                                  # fertility.off, --field height
#   bash scripts/demo.sh tests/data/eight.off --levels 8  # another mesh / other options
#
# A first argument that is not an option replaces the mesh (outputs then go to out/demo-NAME);
# the other arguments are passed to `paragraph segment` (--field and --out override the
# defaults).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"

bash scripts/setup.sh

mesh="tests/data/fertility.off"
if [ $# -gt 0 ] && [ "${1#-}" = "$1" ]; then
  mesh="$1"
  shift
fi
name="$(basename "$mesh")"
name="${name%.*}"
out="out/demo"
[ "$mesh" = "tests/data/fertility.off" ] || out="out/demo-$name"

args=("$@")
have_field=0
have_out=0
prev=""
for a in "${args[@]+"${args[@]}"}"; do
  case "$a" in
    --field|--field=*) have_field=1 ;;
    --out=*) have_out=1; out="${a#--out=}" ;;
    --out) have_out=1 ;;
  esac
  [ "$prev" = "--out" ] && out="$a"
  prev="$a"
done
[ $have_field -eq 1 ] || args=(--field height "${args[@]+"${args[@]}"}")
[ $have_out -eq 1 ] || args+=(--out "$out")

build/paragraph segment "$mesh" "${args[@]}"

case "$out" in /*) dir="$out" ;; *) dir="$root/$out" ;; esac
echo
echo "outputs in $dir:"
echo "  report.json       the JSON report (docs/report.md)"
echo "  labels.txt        primitive id of every input face, in file order"
echo "  segmentation.ply  the mesh, faces colored by primitive"
echo "  segmentation.png  two views of the segmentation"
