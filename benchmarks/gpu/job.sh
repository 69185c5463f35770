#!/usr/bin/env bash
# Runs on the GPU machine after the bundle is unpacked into /tmp/site (see README.md).
set -uo pipefail
export PYTHONPATH=/tmp/site:/tmp/mit:$PWD WARP_CACHE_PATH=/tmp/warpcache  # /tmp/mit: Mitsuba, when a call unpacked it
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv | tee "$OUT/gpu.txt"
mkdir -p "$OUT/results"
for job in "$@"; do
  echo "== $job" | tee -a "$OUT/log.txt"
  bash -c "$job" 2>&1 | tee -a "$OUT/log.txt"
  # After each job, so that a machine taken back mid-run has returned what finished; only this
  # run's records (newer than gpu.txt): the machine returns few files.
  find benchmarks/results -maxdepth 1 -name "*cuda*" -newer "$OUT/gpu.txt" -exec cp {} "$OUT/results/" \;
done
