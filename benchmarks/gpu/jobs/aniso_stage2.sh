# #3: stage 2 (the joint refit through the lookup) and magnitude / Fresnel on the GPU from each
# stage-1 file of aniso_stage1.sh carried in .gpufit/ (carry [".gpu1", ".gpufit"]), side by side:
# most of each run (~380 s on the H100 machine) is host-side numpy, one core each. Tables and
# logs land in $OUT. (Wait on the jobs, not on `pgrep -f`, which matches this shell's own line.)
source benchmarks/gpu/jobs/site.sh
export PYTHONPATH=/tmp/site:$PWD WARP_CACHE_PATH=/tmp/warpcache
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv | tee "$OUT/gpu.txt"
for f in .gpufit/s1_*.npz; do
  n=$(basename "$f" .npz)
  timeout 540 python -m warp_ltc.fit aniso --device cuda:0 --stage1 "$f" --out "$OUT/table_$n.npz" > "$OUT/log_$n.txt" 2>&1 &
done
wait
date -u +%T; tail -n 1 "$OUT"/log_*.txt
