#!/usr/bin/env bash
#SBATCH --job-name=squeal-sweep
#SBATCH --cpus-per-task=1
#
# One shard of a squeal sweep per Slurm array task:
#
#   jid=$(sbatch --parsable --array=1-N scripts/slurm/sweep.sbatch OUT SCENE SWEEP_OPTION...)
#   sbatch --dependency=afterany:$jid scripts/slurm/merge.sbatch OUT
#
# Task K of N runs `squeal sweep SCENE --out OUT SWEEP_OPTION...`, which reads its shard
# from SLURM_ARRAY_TASK_ID / _COUNT / _MIN / _MAX / _STEP and writes OUT/shard-K-of-N/
# (replaced whole on a re-run). SWEEP_OPTION are squeal sweep's (--a1, --a2, --mu, --set,
# --backend, --transient, --max-steps, --jobs), not --shard or --out.
#
# The binary: $SQUEAL_BIN if set (sbatch passes the submitting shell's environment), else
# target/release/squeal under the submit directory, else `squeal` on PATH. --jobs defaults
# to the task's CPUs ($SLURM_CPUS_PER_TASK; raise it with sbatch --cpus-per-task=C).
set -euo pipefail

die() { echo "sweep.sbatch: $*" >&2; exit 2; }

[ $# -ge 2 ] || die "usage: sbatch --array=1-N sweep.sbatch OUT SCENE SWEEP_OPTION..."
out=$1 scene=$2
shift 2
[ -n "${SLURM_ARRAY_TASK_ID:-}" ] || die "not a Slurm array task: submit with sbatch --array=1-N"
jobs=(--jobs "${SLURM_CPUS_PER_TASK:-1}")
for a in "$@"; do
    case $a in
    --shard | --shard=* | --out | --out=*)
        die "$a: the shard comes from the array task and OUT is the first argument" ;;
    --jobs | --jobs=*) jobs=() ;;
    esac
done

squeal=${SQUEAL_BIN:-}
if [ -z "$squeal" ]; then
    if [ -x "${SLURM_SUBMIT_DIR:-.}/target/release/squeal" ]; then
        squeal=${SLURM_SUBMIT_DIR:-.}/target/release/squeal
    elif command -v squeal >/dev/null; then
        squeal=squeal
    else
        die "no squeal binary: set SQUEAL_BIN, build target/release/squeal, or put squeal on PATH"
    fi
fi

echo "sweep.sbatch: task ${SLURM_ARRAY_TASK_ID} of array job ${SLURM_ARRAY_JOB_ID:-?} on $(hostname): $squeal sweep $scene --out $out ${jobs[*]} $*" >&2
exec "$squeal" sweep "$scene" --out "$out" "${jobs[@]}" "$@"
