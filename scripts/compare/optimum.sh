#!/usr/bin/env bash
# Independent validation of the true optimum: direct transcription with CasADi + IPOPT
# (from PyPI, in target/compare-venv; not a dependency of the crate or of CI) from six
# initial guesses each, side by side with `regionmap solve --optimal`: thirteen fixed
# targets for l = 0.2 and l = 0.5, or random ones, e.g.
#   scripts/compare/optimum.sh --random 0.5=100 0.2=50 --jobs 2
set -euo pipefail
cd "$(dirname "$0")/../.."
cargo build --release
venv=target/compare-venv
if [ ! -x "$venv/bin/python" ]; then python3 -m venv "$venv"; fi
"$venv/bin/python" -c "import casadi" 2>/dev/null || "$venv/bin/pip" install -q casadi numpy scipy
"$venv/bin/python" scripts/compare/direct_transcription.py "$@"
