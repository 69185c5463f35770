# #3, one call of up to ~9 device minutes: stage 1 of the anisotropic fit with fresh lobe samples
# every iteration and no polish, far longer than the CPU affords (KT 2022's public fit runs
# thousands of steps on a few thousand fresh samples per cell). Writes $OUT/s1_<samples>_<dirs>_<iters>.npz
# for a later `python -m warp_ltc.fit aniso --stage1 F` (stage 2, on the GPU or the CPU).
source benchmarks/gpu/jobs/site.sh
s1="python -m warp_ltc.fit aniso --device cuda:0 --fresh-samples --polish-iters 0 --stage1-only"
bash benchmarks/gpu/job.sh \
  "date -u +%T; timeout 240 $s1 --samples 1024 --directions 32 --iters 2000 --out \$OUT/s1_1024_32_2000.npz" \
  "date -u +%T; timeout 280 $s1 --samples 2048 --directions 64 --iters 3000 --out \$OUT/s1_2048_64_3000.npz; date -u +%T"
