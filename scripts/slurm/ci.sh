#!/usr/bin/env bash
# The study on a real Slurm: starts a single-node cluster (scripts/slurm/cluster.sh),
# submits the example study as an array of 3 tasks, merges, and checks that every CSV
# and figure equals, byte for byte, those of an unsharded local run and of `--shard
# K/3` runs; then kills a run mid-way and shows that the rerun does only the missing
# jobs. Shuts the cluster down and removes everything on exit. Run from anywhere.
set -euo pipefail
cd "$(dirname "$0")/../.."
root="$(pwd)"
cargo build --release -q
B="$root/target/release/regionmap"
STUDY="$root/tests/data/study-example.toml"
T="$(mktemp -d)"
cleanup() {
    scripts/slurm/cluster.sh stop "$T/cluster" 2>/dev/null || true
    rm -rf "$T"
}
trap cleanup EXIT INT TERM

same() { # same DIR1 DIR2: every file but the manifests byte-identical
    diff -r --exclude=manifest.json "$1" "$2" >/dev/null || {
        echo "FAIL: $1 and $2 differ:" >&2
        diff -rq --exclude=manifest.json "$1" "$2" >&2 || true
        exit 1
    }
}

echo "== local, unsharded"
"$B" study run "$STUDY" --out-dir "$T/local" --no-progress
"$B" study merge "$T/local"
echo "== local, --shard 1/3 … 3/3"
for k in 1 2 3; do
    "$B" study run "$STUDY" --out-dir "$T/shards" --shard "$k/3" --no-progress
done
"$B" study merge "$T/shards"
same "$T/local" "$T/shards"

echo "== Slurm: a single-node cluster, the study as an array of 3 tasks"
t0=$(date +%s%N)
scripts/slurm/cluster.sh start "$T/cluster"
export SLURM_CONF="$T/cluster/slurm.conf"
id=$(sbatch --parsable --array=1-3 --output="$T/slurm-%A_%a.out" \
    --export=ALL,REGIONMAP="$B" scripts/slurm/study.sbatch "$STUDY" "$T/slurm")
echo "submitted array job $id"
# Wait for the array (at most 10 min), polling every 0.2 s (sbatch --wait polls slowly).
states=""
for _ in $(seq 1 3000); do
    states="$(scontrol -o show job "$id" 2>/dev/null | grep -o 'JobState=[A-Z_]*' | sort | uniq -c | tr -s ' ' || true)"
    if [ -n "$states" ] && ! grep -qE 'PENDING|RUNNING|CONFIGURING|COMPLETING' <<<"$states"; then
        break
    fi
    sleep 0.2
done
echo "array job $id:$states"
grep -q "3 JobState=COMPLETED" <<<"$states" || { echo "FAIL: not all 3 tasks completed" >&2; exit 1; }
cat "$T"/slurm-*.out
"$B" study merge "$T/slurm"
t1=$(date +%s%N)
same "$T/local" "$T/slurm"
echo "shards of the array (job: shard, host):"
for m in "$T"/slurm/jobs/*/manifest.json; do
    python3 -c 'import json,sys; e=json.load(open(sys.argv[1])); print(" ", e["job"]["job"], e["job"]["id"], e["run"]["shard"], e["run"]["host"])' "$m"
done
ms=$(((t1 - t0) / 1000000))
printf 'Slurm step (cluster start, array of 3, merge): %d.%03d s wall\n' $((ms / 1000)) $((ms % 1000))
scripts/slurm/cluster.sh stop "$T/cluster"

echo "== a run killed mid-way, then rerun"
BIG="$T/big.toml"
sed 's/^grid = 21/grid = 101/' "$STUDY" >"$BIG"
"$B" study run "$BIG" --out-dir "$T/killed" --no-progress &
pid=$!
for _ in $(seq 1 600); do
    [ -n "$(ls "$T"/killed/jobs/*/manifest.json 2>/dev/null)" ] && break
    sleep 0.05
done
kill -9 "$pid" 2>/dev/null || true
wait "$pid" 2>/dev/null || true
echo "killed after: $(ls "$T"/killed/jobs/*/manifest.json | wc -l) job(s) complete"
"$B" study run "$BIG" --out-dir "$T/killed" --no-progress 2>&1 | tee "$T/rerun.log"
grep -q "skipped" "$T/rerun.log" || { echo "FAIL: the rerun skipped nothing" >&2; exit 1; }
"$B" study merge "$T/killed"
"$B" study run "$BIG" --out-dir "$T/whole" --no-progress
"$B" study merge "$T/whole"
same "$T/killed" "$T/whole"
echo "manifest after the rerun:"
python3 - "$T/killed/manifest.json" <<'PY'
import json, sys
for e in json.load(open(sys.argv[1])):
    print(f"  job {e['job']['job']} {e['job']['id']}: {e['status']}, {e['run']['wall_s']:.2f} s, "
          f"files {', '.join(f['name'] + ' ' + f['sha256'][:12] for f in e['files'])}")
PY
echo "OK: local, sharded, Slurm and killed-then-rerun runs give the same bytes"
