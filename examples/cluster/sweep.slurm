#!/usr/bin/env bash
# A sweep as a Slurm job array: each array task runs one deterministic slice of the same sweep,
# `ngpc sweep merge` joins the slices into exactly what the whole sweep writes.
#
#   export SCENARIO=models/scenarios/coulomb-friction.toml
#   export SWEEP_ARGS="--set plant.coulomb_n=0:0.5:21 --plant engine --plant model"
#   jobid=$(sbatch --parsable --array=1-8 examples/cluster/sweep.slurm)
#   sbatch --dependency=afterok:$jobid --wrap "ngpc sweep merge shards/part-*.csv --csv sweep.csv"
#
# Runs outside Slurm too (SLURM_ARRAY_TASK_ID / SLURM_ARRAY_TASK_COUNT set by hand).
#SBATCH --job-name=ngpc-sweep
#SBATCH --cpus-per-task=2
#SBATCH --output=ngpc-sweep-%A_%a.out
set -euo pipefail
: "${SCENARIO:?set SCENARIO to the scenario file}"
NGPC=${NGPC:-ngpc}
K=${SLURM_ARRAY_TASK_ID:?run as a Slurm array task (or set SLURM_ARRAY_TASK_ID)}
N=${SLURM_ARRAY_TASK_COUNT:?run as a Slurm array task (or set SLURM_ARRAY_TASK_COUNT)}
OUT=${OUT:-shards}
mkdir -p "$OUT"
# shellcheck disable=SC2086 # SWEEP_ARGS is a list of arguments
"$NGPC" sweep "$SCENARIO" ${SWEEP_ARGS:-} --shard "$K/$N" \
  --threads "${SLURM_CPUS_PER_TASK:-0}" --csv "$OUT/part-$K.csv"
