#!/bin/bash
# A mavid Monte Carlo campaign as a Slurm array job: task K of M flies the K-th slice of the
# runs (the same runs whatever the split), writing its shard; merge them when all are done:
#   mkdir -p shards && jobid=$(sbatch --parsable examples/cluster/monte_carlo.sbatch)
#   sbatch --dependency=afterany:$jobid --wrap 'mavid merge shards/*.json --json > campaign.json'
# A shard whose runs did not all succeed exits 1 (its JSON is complete all the same), hence
# afterany rather than afterok.
#SBATCH --job-name=mavid-mc
#SBATCH --array=1-50
#SBATCH --cpus-per-task=8
#SBATCH --time=01:00:00
#SBATCH --output=shards/%A_%a.log
set -u
RUNS=${RUNS:-100000}
SEED=${SEED:-1}
export RAYON_NUM_THREADS=$SLURM_CPUS_PER_TASK
mavid fly models/avcaaf.toml --mission missions/avcaaf_triangle.toml --gains gains/avcaaf.toml \
    --monte-carlo "$RUNS" --seed "$SEED" \
    --shard "$SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT" --json \
    > "shards/shard_$SLURM_ARRAY_TASK_ID.json"
