#!/usr/bin/env bash
# One shard of a regionmap study as a task of a Slurm job array.
#
#   sbatch --array=1-N scripts/slurm/study.sbatch STUDY.toml DIR
#   # when all tasks are done:
#   regionmap study merge DIR
#
# Each task runs `regionmap study run` without --shard: regionmap reads its shard from
# SLURM_ARRAY_TASK_ID and SLURM_ARRAY_TASK_COUNT (MIN/MAX/STEP), so task K of N takes
# the jobs j with j mod N = K - 1. DIR must be on a file system every node sees. A task
# that is rerun (or the whole array) only does the jobs whose files are missing or do
# not verify. Set REGIONMAP to the binary if `regionmap` is not on the nodes' PATH.
#SBATCH --job-name=regionmap-study
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=2
#SBATCH --time=12:00:00
set -euo pipefail
if [ $# -ne 2 ]; then
    echo "usage: sbatch --array=1-N $0 STUDY.toml DIR" >&2
    exit 2
fi
: "${SLURM_ARRAY_TASK_ID:?not run as a task of a job array (sbatch --array=1-N)}"
# The map of one job is parallel (rayon): use the CPUs Slurm gave this task.
export RAYON_NUM_THREADS="${SLURM_CPUS_PER_TASK:-1}"
exec "${REGIONMAP:-regionmap}" study run "$1" --out-dir "$2" --no-progress
