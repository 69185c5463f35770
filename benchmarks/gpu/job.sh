#!/usr/bin/env bash
# Runs on the GPU machine after the bundle is unpacked into /tmp/site (see README.md).
set -uo pipefail
export PYTHONPATH=/tmp/site:/tmp/mit:$PWD WARP_CACHE_PATH=/tmp/warpcache  # /tmp/mit: Mitsuba, when a call unpacked it
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv | tee "$OUT/gpu.txt"
for job in "$@"; do
  echo "== $job" | tee -a "$OUT/log.txt"
  bash -c "$job" 2>&1 | tee -a "$OUT/log.txt"
done
mkdir -p "$OUT/results" && find benchmarks/results -maxdepth 1 -name "*cuda*" -newer "$OUT/gpu.txt" -exec cp {} "$OUT/results/" \;  # only this run's records: the machine returns few files
