#!/usr/bin/env bash
# The GPU benchmark table in one command: builds the release binary (unless SWARMLIGHT_BIN
# names one, e.g. a stripped binary carried to a machine without a registry), prints the
# adapter, the step rates of the CPU and GPU backends (and the gpu-plain baseline) at 10k,
# 100k and 1M drones, the device time of each kernel, flies the 10k show (logo_10k) on the
# GPU with its phase timings, and times the verdict over 20 seeds batched and one by one. Usage, from the repository root:
#   bash assets/scripts/gpu-bench.sh [OUT_DIR]
# (This script lives under assets/scripts/ because the repository keeps its top level to
# Cargo.toml, src, shaders, tests, assets, README.md, .ci.)
set -euo pipefail
cd "$(dirname "$0")/../.."
out="${1:-out/gpu-bench}"
mkdir -p "$out"
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp/xdg-runtime-$(id -u)}"
mkdir -p "$XDG_RUNTIME_DIR" && chmod 700 "$XDG_RUNTIME_DIR"
bin="${SWARMLIGHT_BIN:-}"
if [ -z "$bin" ]; then
  cargo build --release --quiet
  bin=target/release/swarmlight
fi
"$bin" adapters | tee "$out/adapter.txt"
# Step rates: the fixed-wing PH step, median of 3 repetitions of at least 2e7 drone-steps.
"$bin" bench --backend cpu,gpu --drones 10000,100000,1000000 --work 2e7 --reps 3 \
  --json "$out/bench.json" | tee "$out/bench.md"
# Device time per kernel (timestamp queries), full step and gpu-plain, at 10k and 1M.
"$bin" bench --kernels --drones 10000,1000000 --work 2e7 | tee "$out/kernels.md" || true
# The show step (multirotor, CBF filter on) at 10k and 100k.
"$bin" bench --filter --backend cpu,gpu --drones 10000,100000 --reps 3 | tee "$out/bench_filter.md"
# Its kernels: the multirotor step without and with the filter, at 10k and 100k.
"$bin" bench --kernels --filter --drones 10000,100000 --work 2e7 | tee "$out/kernels_filter.md" || true
# The serial CPU step by stage on the same lattice (the host's cores, to set against the GPU's
# kernels; a quieter machine than the 2-core ones the docs' table came from).
"$bin" bench --stages --drones 10000,100000 --work 2e7 --reps 3 | tee "$out/stages.md"
# A flight's sample reduced on the host and on the GPU.
"$bin" bench --sample --drones 16000,100000,1000000 --reps 11 | tee "$out/sample.md" || true
# A 10k show planned, flown on the GPU and certified, with its phases.
"$bin" show assets/shows/logo_10k.toml --out "$out/logo_10k" --backend gpu --quiet \
  | tee "$out/show.txt" | grep -E "simulated|phases|min distance" || true
# The verdict over 20 seeds, the seeds as one GPU swarm against one flight after another
# (--worlds 1), for the 64-drone first show and the 500-drone dense show.
for sh in first_show dense_500; do
  for k in 20 1; do
    "$bin" show "assets/shows/$sh.toml" --seeds 20 --backend gpu --worlds "$k" --quiet \
      --out "$out/verdict_${sh}_worlds$k" 2>/dev/null | grep "seeds in" \
      | tee -a "$out/verdict_worlds.txt" || true
  done
done
echo "wrote $out/{adapter.txt,bench.md,bench.json,kernels.md,bench_filter.md,kernels_filter.md,stages.md,sample.md,show.txt,verdict_worlds.txt}"
