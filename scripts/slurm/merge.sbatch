#!/usr/bin/env bash
#SBATCH --job-name=squeal-merge
#SBATCH --cpus-per-task=1
#
# Join the shards of a job-array sweep (scripts/slurm/sweep.sbatch) into OUT/sweep.csv,
# OUT/sweep.json and the heat maps, the same bytes a single-machine `squeal sweep` writes:
#
#   sbatch --dependency=afterany:$jid scripts/slurm/merge.sbatch OUT [N] [MERGE_OPTION...]
#
# It merges every OUT/shard-*-of-N/ (N: the array's task count; all shard-*-of-*/ when not
# given). `squeal merge` refuses shards of another scene, grid or squeal version and names
# any missing shard, so a failed array task makes this job fail with that message.
# afterany, not afterok: with afterok a failed task leaves this job pending forever
# (DependencyNeverSatisfied) instead of failing with the name of the missing shard.
# The binary is found as in sweep.sbatch (SQUEAL_BIN, target/release/squeal, PATH).
set -euo pipefail

die() { echo "merge.sbatch: $*" >&2; exit 2; }

[ $# -ge 1 ] || die "usage: sbatch [--dependency=afterany:JOBID] merge.sbatch OUT [N] [MERGE_OPTION...]"
out=$1
shift
n='*'
if [ $# -gt 0 ] && [[ $1 =~ ^[0-9]+$ ]]; then
    n=$1
    shift
fi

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

shopt -s nullglob
# shellcheck disable=SC2206 # the glob is the point
shards=("$out"/shard-*-of-$n)
[ ${#shards[@]} -gt 0 ] || {
    echo "merge.sbatch: no shard directories $out/shard-*-of-$n: did every array task fail?" >&2
    exit 1
}
echo "merge.sbatch: $squeal merge ${shards[*]} --out $out $*" >&2
exec "$squeal" merge "${shards[@]}" --out "$out" "$@"
