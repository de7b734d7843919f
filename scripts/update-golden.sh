#!/usr/bin/env bash
# Regenerates the reference images of the regression test (tests/golden/*.png) on purpose,
# after a deliberate change to a figure. Look at them before committing.
set -euo pipefail
cd "$(dirname "$0")/.."
REGIONMAP_UPDATE_GOLDEN=1 cargo test --release --test golden -- --test-threads=1
ls -l tests/golden/
