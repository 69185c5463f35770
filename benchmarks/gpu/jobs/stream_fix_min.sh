# #8, for a call of about 6 device minutes: after 3be8605 (the loop's non-blocking streams),
# dense curly hair at beta 1, k 1 2 4, up to 1024 spp for the bias-below-noise check (~3.5 min),
# then straight at k 1 4 if time is left.
source benchmarks/gpu/jobs/site.sh
hair="python -m benchmarks.hair_neural --device cuda:0 --ref-spp 2048 --pt-spp 16 64 256 --neural-spp 64 256 --reps 1 --nrc-betas --betas 1"
bash benchmarks/gpu/job.sh \
  "date -u +%T; timeout 220 $hair --scenes hair_dense_curly --samples-per-iteration 1 2 4 --neural-spp 64 256 1024" \
  "date -u +%T; timeout 130 $hair --scenes hair_dense --samples-per-iteration 1 4; date -u +%T"
