#!/usr/bin/env bash
# One shard of a dfacs Monte Carlo campaign (see the Monte Carlo section of GUIDE.md).
#
#   sbatch --array=0-31 scripts/slurm_montecarlo.sh SCENARIO N OUTDIR
#   dfacs merge OUTDIR/shard-* --out OUTDIR/merged
#
# Shard K of M = SLURM_ARRAY_TASK_ID of SLURM_ARRAY_TASK_COUNT runs the
# realisations i with i % M == K into OUTDIR/shard-K-of-M; an existing shard
# directory is resumed, so a requeued task continues where it stopped. Set
# the three SLURM_* variables by hand to run it anywhere else (GNU parallel).
# DFACS names the binary (default: dfacs on PATH, else target/release/dfacs).
#
#SBATCH --job-name=dfacs-mc
#SBATCH --cpus-per-task=2
#SBATCH --time=02:00:00
#SBATCH --output=dfacs-mc-%A_%a.log
set -euo pipefail

if [ $# -ne 3 ]; then
    echo "usage: $0 SCENARIO N OUTDIR" >&2
    exit 2
fi
scenario=$1
n=$2
outdir=$3
k=${SLURM_ARRAY_TASK_ID:?set SLURM_ARRAY_TASK_ID (shard index K)}
m=${SLURM_ARRAY_TASK_COUNT:?set SLURM_ARRAY_TASK_COUNT (number of shards M)}
threads=${SLURM_CPUS_PER_TASK:-1}
if [ -z "${DFACS:-}" ]; then
    if command -v dfacs >/dev/null 2>&1; then
        DFACS=dfacs
    else
        DFACS="${CARGO_TARGET_DIR:-target}/release/dfacs"
    fi
fi

dir="$outdir/shard-$k-of-$m"
mkdir -p "$outdir"
if [ -f "$dir/campaign.json" ]; then
    exec "$DFACS" montecarlo --resume "$dir" --threads "$threads" --quiet
else
    exec "$DFACS" montecarlo --scenario "$scenario" --realizations "$n" \
        --shard "$k/$m" --threads "$threads" --quiet --out "$dir"
fi
