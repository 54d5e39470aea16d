#!/bin/bash
# A swarmlight sweep as a Slurm job array: one array task per slice of the manifest. Each
# task reads SLURM_ARRAY_TASK_ID, flies its runs into $OUT/runs/ (a finished run is skipped,
# so a requeued or re-submitted task resumes), and writes nothing outside its runs' folders
# but the manifest, which every task writes identically and atomically. $OUT must be on a
# file system every node sees.
#
#   sbatch --array=0-59 assets/deploy/slurm/sweep.sbatch   # the windy demo: 60 runs, CHUNK=1
#   sbatch --dependency=afterany:<jobid> --wrap "swarmlight sweep --collect $OUT"
#
# With CHUNK=K, submit --array=0-$(( (runs + K - 1) / K - 1 )).
#SBATCH --job-name=swarmlight-sweep
#SBATCH --array=0-59
#SBATCH --cpus-per-task=2
#SBATCH --mem=2G
#SBATCH --time=00:30:00
#SBATCH --output=swarmlight-sweep-%A_%a.out
set -euo pipefail

SWEEP=${SWEEP:-assets/sweeps/windy_demo.toml}
OUT=${OUT:-out/sweep}
CHUNK=${CHUNK:-1}
SWARMLIGHT=${SWARMLIGHT:-swarmlight}

# Runs of one slice go one after another, each on the task's cores.
"$SWARMLIGHT" sweep "$SWEEP" --out "$OUT" --chunk "$CHUNK" --jobs 1
