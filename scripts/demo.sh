#!/usr/bin/env bash
# The main job: install and build (scripts/setup.sh), then segment the genus-4 fertility model
# with the height function and write the report, labels, colored PLY and picture to out/demo;
# then unwrap the same mesh with the same options into a UV atlas: unwrap.obj (one vt per face
# corner), unwrap.json and the layout pictures uv-layout.svg and uv-layout.png, in the same
# directory.
#
#   bash scripts/demo.sh                                  # fertility.off, --field height
#   bash scripts/demo.sh tests/data/eight.off --levels 8  # another mesh / other options
#
# A first argument that is not an option replaces the mesh (outputs then go to out/demo-NAME);
# the other arguments are passed to `paragraph segment` and `paragraph unwrap` (--field and
# --out override the defaults; chart options such as --weights, --disk, --cylinder,
# --charts, --reduce-stretch, --fixed-boundary, --stretch-threshold, --margin go to unwrap only).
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

# Split the arguments: --out DIR is taken here, chart options go to unwrap only, the rest
# (segmentation options) to both commands.
seg_args=()
chart_args=()
have_field=0
prev=""
for a in "$@"; do
  case "$prev" in
    --out) out="$a"; prev=""; continue ;;
    --weights|--disk|--cylinder|--charts|--stretch-threshold|--max-splits|--margin)
      chart_args+=("$a"); prev=""; continue ;;
  esac
  case "$a" in
    --out) prev="$a"; continue ;;
    --out=*) out="${a#--out=}"; prev=""; continue ;;
    --weights|--disk|--cylinder|--charts|--stretch-threshold|--max-splits|--margin)
      chart_args+=("$a"); prev="$a"; continue ;;
    --weights=*|--disk=*|--cylinder=*|--charts=*|--stretch-threshold=*|--max-splits=*|--margin=*|--reduce-stretch|--fixed-boundary)
      chart_args+=("$a"); prev=""; continue ;;
    --field|--field=*) have_field=1 ;;
  esac
  seg_args+=("$a")
  prev="$a"
done
[ $have_field -eq 1 ] || seg_args=(--field height "${seg_args[@]+"${seg_args[@]}"}")

# unwrap writes its own report: a --json or --labels meant for segment is not repeated.
unwrap_args=()
skip=0
for a in "${seg_args[@]}"; do
  if [ $skip -eq 1 ]; then skip=0; continue; fi
  case "$a" in
    --json|--labels) skip=1; continue ;;
    --json=*|--labels=*) continue ;;
  esac
  unwrap_args+=("$a")
done

build/paragraph segment "$mesh" "${seg_args[@]}" --out "$out"
echo
build/paragraph unwrap "$mesh" "${unwrap_args[@]}" "${chart_args[@]+"${chart_args[@]}"}" \
  --out "$out/unwrap.obj" --json "$out/unwrap.json" --svg "$out/uv-layout.svg" --png "$out/uv-layout.png"

case "$out" in /*) dir="$out" ;; *) dir="$root/$out" ;; esac
echo
echo "outputs in $dir:"
echo "  report.json       the JSON report (docs/report.md)"
echo "  labels.txt        primitive id of every input face, in file order"
echo "  segmentation.ply  the mesh, faces colored by primitive"
echo "  segmentation.png  two views of the segmentation"
echo "  unwrap.obj        the input's polygons with one UV per face corner (the atlas)"
echo "  unwrap.json       the unwrap report: segmentation keys plus charts and atlas totals"
echo "  uv-layout.svg     the UV layout in the unit square, charts colored by primitive type"
echo "  uv-layout.png     the same layout as a 1024x1024 picture"
