#!/bin/bash
# A swarmlight wind envelope as a Slurm job array: one array task per wind direction (or per
# CHUNK of them). Each task reads SLURM_ARRAY_TASK_ID, walks its directions' speeds upwards
# (a cell stops at its first failing seed, a direction at its first failing speed: the early
# stopping works within a task, since each speed's cell depends on the one below), and keeps
# every cell it ends in $OUT/cells/ (atomically; a requeued or re-submitted task reads them
# back and flies only the rest). $OUT must be on a file system every node sees. Collect:
#
#   sbatch --array=0-7 assets/deploy/slurm/envelope.sbatch     # 8 directions, CHUNK=1
#   sbatch --dependency=afterany:<jobid> --wrap "swarmlight envelope --collect $OUT"
#
# The default is the record show (15,947 drones), no site (SITE=FILE gives one), 20 seeds a
# cell; the seeds of a cell fly --cpus-per-task at a time. With CHUNK=K, submit
# --array=0-$(( (8 + K - 1) / K - 1 )). Every task must be given the same flags: the cells
# carry a fingerprint of the show, the flags and the grid, and a task with other flags refuses
# the folder.
#SBATCH --job-name=swarmlight-envelope
#SBATCH --array=0-7
#SBATCH --cpus-per-task=16
#SBATCH --mem=32G
#SBATCH --time=12:00:00
#SBATCH --output=swarmlight-envelope-%A_%a.out
set -euo pipefail

SHOW=${SHOW:-assets/shows/record_16k.toml}
SITE=${SITE:-}
OUT=${OUT:-out/envelope}
CHUNK=${CHUNK:-1}
SEEDS=${SEEDS:-20}
SPEEDS=${SPEEDS:-0:16:1}
WIND_AT=${WIND_AT:-10}
TURBULENCE=${TURBULENCE:-light}
SWARMLIGHT=${SWARMLIGHT:-swarmlight}

site=()
if [ -n "$SITE" ]; then site=(--site "$SITE"); fi
"$SWARMLIGHT" envelope "$SHOW" "${site[@]}" --out "$OUT" --chunk "$CHUNK" \
    --seeds "$SEEDS" --speeds "$SPEEDS" --wind-at "$WIND_AT" --turbulence "$TURBULENCE" --quiet
