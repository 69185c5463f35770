# #3, one call of ~6-9 device minutes: stage 1 at the size of KT 2022's public fit (10^4 steps on
# fresh lobe samples, 64 directions, the L1 of sorted projections = W1, no polish). Writes
# $OUT/s1_w1_1024_64_10000.npz, to score through the lookup alone on the CPU (a table whose m is
# canonical_forward(stage1_minv), as in RESULTS.md) and to give `python -m warp_ltc.fit aniso --stage1 F` (stage 2).
source benchmarks/gpu/jobs/site.sh
bash benchmarks/gpu/job.sh \
  "date -u +%T; timeout 540 python -m warp_ltc.fit aniso --device cuda:0 --fresh-samples --polish-iters 0 --stage1-only --sw-power 1 --samples 1024 --directions 64 --iters 10000 --out \$OUT/s1_w1_1024_64_10000.npz; date -u +%T"
