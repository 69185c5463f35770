# #8, one call of about 9 device minutes, at the commit with the loop's non-blocking streams (3be8605+):
# dense curly at beta 1, k 1 2 4 up to 1024 spp (speed-up and bias below hair-pt's 1024-spp noise),
# then beta 13 (linear output) and the NRC baseline at beta 1, then straight at k 1 4.
source benchmarks/gpu/jobs/site.sh
hair="python -m benchmarks.hair_neural --device cuda:0 --ref-spp 2048 --pt-spp 16 64 256 --reps 1"
bash benchmarks/gpu/job.sh \
  "date -u +%T; timeout 260 $hair --scenes hair_dense_curly --pt-spp 16 64 256 1024 --nrc-betas --betas 1 --samples-per-iteration 1 2 4 --neural-spp 64 256 1024" \
  "date -u +%T; timeout 150 $hair --scenes hair_dense_curly --nrc-betas 1 --betas 13 --samples-per-iteration 1 --neural-spp 64 256 --tag beta13_nrc" \
  "date -u +%T; timeout 130 $hair --scenes hair_dense --nrc-betas --betas 1 --samples-per-iteration 1 4 --neural-spp 64 256; date -u +%T"
