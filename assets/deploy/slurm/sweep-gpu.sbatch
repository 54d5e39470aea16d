#!/bin/bash
# A swarmlight sweep on GPU nodes: the job array of sweep.sbatch, each task on one GPU
# (--gres=gpu:1) with `sweep --backend gpu`, so every run of its slice flies on the GPU
# backend, one after another (a "sim.backend" parameter of the sweep still wins for its own
# runs). A task whose node has no usable GPU fails its runs with "no GPU adapter" in each
# run folder's error.txt; re-submitting the task on a GPU node resumes them.
#
#   sbatch --array=0-14 assets/deploy/slurm/sweep-gpu.sbatch   # the windy demo: 60 runs, CHUNK=4
#   sbatch --dependency=afterany:<jobid> --wrap "swarmlight sweep --collect $OUT"
#
# With CHUNK=K, submit --array=0-$(( (runs + K - 1) / K - 1 )). The node needs the NVIDIA
# driver's Vulkan ICD (the driver package installs it) and the Vulkan loader (libvulkan1).
#SBATCH --job-name=swarmlight-sweep-gpu
#SBATCH --array=0-14
#SBATCH --gres=gpu:1
#SBATCH --cpus-per-task=2
#SBATCH --mem=4G
#SBATCH --time=00:30:00
#SBATCH --output=swarmlight-sweep-gpu-%A_%a.out
set -euo pipefail

SWEEP=${SWEEP:-assets/sweeps/windy_demo.toml}
OUT=${OUT:-out/sweep}
CHUNK=${CHUNK:-4}
SWARMLIGHT=${SWARMLIGHT:-swarmlight}

# Runs of one slice go to the task's GPU one after another.
"$SWARMLIGHT" sweep "$SWEEP" --out "$OUT" --chunk "$CHUNK" --backend gpu --jobs 1
