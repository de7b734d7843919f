#!/usr/bin/env bash
# Regenerates the full-size figures under output/ that the README shows.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release
rm_csv() { rm -f output/*.csv; }
B=target/release/regionmap
$B --l 0.2 --out output/fig2.svg --no-progress
$B --l 0.2 --out output/fig2.png --no-progress
$B --l 0.2 --out output/fig2.pdf --no-progress
$B --l 0.5 --out output/fig2-l0.5.png --no-progress
$B trajectory --target 1,2 --out output/fig3.svg --csv output/fig3.csv
$B trajectory --target 1,2 --out output/fig3.png
$B trajectory --target 1,2 --out output/fig3.pdf
$B arm --target 1,2 --out output/arm.svg
$B arm --target 1,2 --out output/arm.png
$B arm --target 1,2 --out output/arm.pdf
$B sweep --l 0.2 --csv output/tmap.csv --out output/tmap.png --no-progress
$B sweep --l 0.5 --csv output/tmap-l0.5.csv --out output/tmap-l0.5.png --no-progress
$B sweep --optimal --l 0.5 --grid 61 --csv output/gap-l0.5.csv --out output/gap-l0.5.png --no-progress
# The time-optimal control: Fig. 3, the arm, the comparison, the maps of optimal structures.
$B trajectory --optimal --l 0.5 --target 1,2 --out output/fig3-optimal-l0.5.png
$B trajectory --optimal --l 0.5 --target 1,-3 --out output/fig3-optimal-singular.png
$B trajectory --optimal --compare --l 0.5 --target 1,-3 --out output/fig3-compare-singular.png
$B trajectory --optimal --compare --l 0.5 --target 1,-3 --out output/fig3-compare-singular.pdf
$B arm --optimal --l 0.5 --target 1,2 --out output/arm-optimal-l0.5.png
$B arm --optimal --l 0.5 --target 1,-3 --out output/arm-optimal-singular.png
$B sweep --optimal --l 0.2 --grid 61 --csv output/structure-l0.2.csv --out output/structure-l0.2.png --color-by structure --no-progress
$B sweep --optimal --l 0.5 --grid 61 --csv output/structure-l0.5.csv --out output/structure-l0.5.png --color-by structure --no-progress
# A study: the atlas of 12 arms (docs/study-atlas.toml).
study_dir="$(mktemp -d)"
$B study run docs/study-atlas.toml --out-dir "$study_dir" --no-progress
$B study merge "$study_dir"
cp "$study_dir/atlas.png" output/atlas.png
rm -rf "$study_dir"
rm_csv  # the CSV files are not committed (see .gitignore); the figures are
ls -l output/
