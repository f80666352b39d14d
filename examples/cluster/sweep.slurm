#!/usr/bin/env bash
# A sweep as a Slurm job array: each array task runs one deterministic slice of the same sweep
# (`--shard auto` reads SLURM_ARRAY_TASK_ID, _MIN, _STEP and _COUNT, so --array=1-8, 0-7 or
# 0-14:2 each give the slices 1 to 8), and `ngpc sweep merge` joins the slices into exactly what
# the whole sweep writes, or refuses naming what is missing.
#
#   export SCENARIO=models/scenarios/coulomb-friction.toml
#   export SWEEP_ARGS="--set plant.coulomb_n=0:0.5:21 --plant engine --plant model"
#   jobid=$(sbatch --parsable --array=1-8 examples/cluster/sweep.slurm)
#   sbatch --dependency=afterok:$jobid --wrap "ngpc sweep merge shards/part-*.csv --csv sweep.csv"
#
# tests/it/cluster.rs runs this script as Slurm would, once per task with those variables set.
#SBATCH --job-name=ngpc-sweep
#SBATCH --cpus-per-task=2
#SBATCH --output=ngpc-sweep-%A_%a.out
set -euo pipefail
: "${SCENARIO:?set SCENARIO to the scenario file}"
NGPC=${NGPC:-ngpc}
OUT=${OUT:-shards}
mkdir -p "$OUT"
# shellcheck disable=SC2086 # SWEEP_ARGS is a list of arguments
"$NGPC" sweep "$SCENARIO" ${SWEEP_ARGS:-} --shard auto \
  --threads "${SLURM_CPUS_PER_TASK:-0}" --csv "$OUT/part-{shard}.csv"
