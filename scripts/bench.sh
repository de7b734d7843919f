#!/usr/bin/env bash
# Runs the benchmarks in release and prints their medians.
#   scripts/bench.sh            divan benches (benches/pipeline.rs, benches/integrator.rs)
#   scripts/bench.sh --compare  also the independent Python baseline of the paper's example
#                               (scipy solve_ivp + fsolve, in target/compare-venv from PyPI)
#                               and the ratio baseline / regionmap per solve
set -euo pipefail
cd "$(dirname "$0")/.."
out=target/bench.txt
mkdir -p target
cargo bench --bench pipeline --bench integrator 2>/dev/null | tee "$out"

# Medians (third column of divan's table) of the named benchmarks.
median() { awk -v name="$1" -F'│' '$0 ~ name { split($3, a, " "); print a[1], a[2]; exit }' "$out"; }
echo
echo "medians:"
for b in three_switch_solve_cold boundary_point boundary_branch boundary_four_branches default_map_end_to_end; do
  printf '  %-26s %s\n' "$b" "$(median "$b")"
done

if [ "${1:-}" = "--compare" ]; then
  venv=target/compare-venv
  if [ ! -x "$venv/bin/python" ]; then
    python3 -m venv "$venv"
    "$venv/bin/pip" install -q numpy scipy
  fi
  json=$("$venv/bin/python" scripts/compare/paper_example.py --json)
  echo
  echo "baseline: $json"
  read -r value unit <<<"$(median three_switch_solve_cold)"
  python3 - "$json" "$value" "$unit" <<'PY'
import json, sys
base = json.loads(sys.argv[1])["median_seconds"]
scale = {"ns": 1e-9, "µs": 1e-6, "us": 1e-6, "ms": 1e-3, "s": 1.0}[sys.argv[3]]
ours = float(sys.argv[2]) * scale
print(f"per solve: baseline {base * 1e3:.2f} ms, regionmap {ours * 1e6:.1f} µs, "
      f"ratio baseline / regionmap = {base / ours:.0f}")
PY
fi
