#!/usr/bin/env bash
#SBATCH --job-name=squeal-propensity
#SBATCH --cpus-per-task=1
#
# One shard of a squeal propensity study (Monte Carlo) per Slurm array task:
#
#   jid=$(sbatch --parsable --array=1-N scripts/slurm/propensity.sbatch OUT SCENE \
#         --dist friction.mu=uniform:0.1:0.2 --samples 100000 --seed 1)
#   sbatch --dependency=afterany:$jid scripts/slurm/merge.sbatch OUT N
#
# Task K of N runs `squeal propensity SCENE --out OUT PROPENSITY_OPTION...`, which reads its
# shard from SLURM_ARRAY_TASK_ID / _COUNT / _MIN / _MAX / _STEP, draws the samples i with
# i % N == K - 1 (draw i's values depend on the seed and i only) and writes
# OUT/shard-K-of-N/ (propensity.csv, propensity.json; replaced whole on a re-run).
# merge.sbatch then writes OUT/propensity.csv, propensity.json and the figures, the bytes
# of a single-machine run. PROPENSITY_OPTION are squeal propensity's (--dist, --samples,
# --seed, --set, --jobs), not --shard or --out.
#
# The binary is found as in sweep.sbatch: $SQUEAL_BIN, else target/release/squeal under
# the submit directory, else `squeal` on PATH. --jobs defaults to $SLURM_CPUS_PER_TASK.
set -euo pipefail

die() { echo "propensity.sbatch: $*" >&2; exit 2; }

[ $# -ge 2 ] || die "usage: sbatch --array=1-N propensity.sbatch OUT SCENE PROPENSITY_OPTION..."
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

echo "propensity.sbatch: task ${SLURM_ARRAY_TASK_ID} of array job ${SLURM_ARRAY_JOB_ID:-?} on $(hostname): $squeal propensity $scene --out $out ${jobs[*]} $*" >&2
exec "$squeal" propensity "$scene" --out "$out" "${jobs[@]}" "$@"
