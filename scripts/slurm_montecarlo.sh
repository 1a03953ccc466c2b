#!/usr/bin/env bash
# One task of a dfacs Monte Carlo job array (see the Monte Carlo section of GUIDE.md).
#
#   sbatch --array=0-31 scripts/slurm_montecarlo.sh SCENARIO N OUTDIR [SHARDS]
#   dfacs merge OUTDIR --out OUTDIR/merged
#
# Task K runs (or resumes) shard K of the campaign into OUTDIR/shard-K-of-M.
# The shard count M is fixed for OUTDIR by its first task, in OUTDIR/plan.json
# (scenario hash, N, seed, M): SHARDS if given, else the size of the array
# that task belongs to. Any later task, requeued or resubmitted alone
# (`sbatch --array=3 ...` with the same arguments), runs shard K of that
# plan, so it resumes shard-3-of-32 rather than starting a new split; an
# index the plan has no shard for, or another campaign into OUTDIR, is
# refused. Set the SLURM_* variables by hand to run it anywhere else (GNU
# parallel). DFACS names the binary (default: dfacs on PATH, else
# target/release/dfacs).
#
# Exit status: dfacs's (0 done, 75 stopped by SIGTERM with the shard's
# files complete: resubmit the index to resume, 1 an error).
#
#SBATCH --job-name=dfacs-mc
#SBATCH --cpus-per-task=2
#SBATCH --time=02:00:00
#SBATCH --output=dfacs-mc-%A_%a.log
set -euo pipefail

if [ $# -lt 3 ] || [ $# -gt 4 ]; then
    echo "usage: $0 SCENARIO N OUTDIR [SHARDS]" >&2
    exit 2
fi
scenario=$1
n=$2
outdir=$3
k=${SLURM_ARRAY_TASK_ID:?set SLURM_ARRAY_TASK_ID (the task index K)}
if [ $# -eq 4 ]; then
    task="$k/$4"
else
    count=${SLURM_ARRAY_TASK_COUNT:?set SLURM_ARRAY_TASK_COUNT (the number of tasks)}
    # The array's size is the campaign's shard count only for an array of
    # the indices 0..count-1 (a first submission); a resubmission of chosen
    # indices (--array=3, --array=1,5) passes K alone: the plan has M.
    if [ "${SLURM_ARRAY_TASK_MIN:-0}" -eq 0 ] &&
        [ "${SLURM_ARRAY_TASK_MAX:-$((count - 1))}" -eq $((count - 1)) ]; then
        task="$k/$count"
    else
        task="$k"
    fi
fi
threads=${SLURM_CPUS_PER_TASK:-1}
if [ -z "${DFACS:-}" ]; then
    if command -v dfacs >/dev/null 2>&1; then
        DFACS=dfacs
    else
        DFACS="${CARGO_TARGET_DIR:-target}/release/dfacs"
    fi
fi

# exec: SIGTERM (scancel, preemption, --signal=B:TERM@60) reaches dfacs,
# which stops within seconds with the shard's files complete.
exec "$DFACS" montecarlo --scenario "$scenario" --realizations "$n" --array "$task" \
    --threads "$threads" --quiet --out "$outdir"
