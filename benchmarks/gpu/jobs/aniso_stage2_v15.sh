# #3 (not run yet: no machine could be started, 2026-12-22): v1.5's stage 2 on the H100 machine from the shipped stage-1 nodes (its stage1_minv, iso
# slice already in: --no-iso-slice, whose CPU Warp lookup the bundle cannot compile), timed, the
# training lights' integrals on its 16 cores (threads); then stage-2 variants reusing those
# lights (--targets-cache). Tables and logs land in $OUT; scored on the CPU by
# benchmarks/ltc_tables.py --aniso-table.
source benchmarks/gpu/jobs/site.sh
export PYTHONPATH=/tmp/site:$PWD WARP_CACHE_PATH=/tmp/warpcache
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv | tee "$OUT/gpu.txt"
fit="python -m warp_ltc.fit aniso --device cuda:0 --stage1 warp_ltc/data/ltc_aniso.npz --no-iso-slice --targets-cache /tmp/lights.npz"
date -u +%T
timeout 255 $fit --out "$OUT/t_v15.npz" > "$OUT/log_v15.txt" 2>&1; tail -c 300 "$OUT/log_v15.txt"; date -u +%T
for w in 2; do
  timeout 40 $fit --refine-tail-weight $w --out "$OUT/t_tw$w.npz" > "$OUT/log_tw$w.txt" 2>&1; tail -c 200 "$OUT/log_tw$w.txt"; date -u +%T
done
