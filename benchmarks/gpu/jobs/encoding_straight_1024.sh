# #8, one short call (~3 device minutes): the hash-grid backends (torch vs Warp) on CUDA, then dense
# straight hair at 1024 spp for the bias-below-noise check at the current commit.
source benchmarks/gpu/jobs/site.sh
bash benchmarks/gpu/job.sh \
  "date -u +%T; timeout 70 python -m benchmarks.neural_encoding --device cuda:0 --selftest --json \$OUT/results/neural_encoding_cuda0.json" \
  "date -u +%T; timeout 150 python -m benchmarks.hair_neural --device cuda:0 --ref-spp 2048 --pt-spp 64 256 1024 --reps 1 --scenes hair_dense --nrc-betas --betas 1 --samples-per-iteration 1 --neural-spp 1024 --tag 1024spp; date -u +%T"
