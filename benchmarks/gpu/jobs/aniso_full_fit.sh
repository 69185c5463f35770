# #3: the whole anisotropic fit on the GPU machine with the shipped defaults (v1.6), timed by the
# CLI: stage 1 on the GPU while a child process integrates stage 2's training lights on the CPU
# cores (training_lights.py), then stage 2 and the magnitude / Fresnel tables on the GPU.
# Writes $OUT/ltc_aniso_gpu.npz and its log; scored on the CPU by
# `python -m benchmarks.ltc_tables --aniso-table F`.
source benchmarks/gpu/jobs/site.sh
export PYTHONPATH=/tmp/site:$PWD WARP_CACHE_PATH=/tmp/warpcache
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv | tee "$OUT/gpu.txt"
{ nproc; grep -m1 "model name" /proc/cpuinfo; } | tee -a "$OUT/gpu.txt"
date -u +%T
timeout 560 python -m warp_ltc.fit aniso --device cuda:0 --out "$OUT/ltc_aniso_gpu.npz" > "$OUT/log_fit.txt" 2>&1
echo "rc=$?"; date -u +%T; tail -c 1500 "$OUT/log_fit.txt"
