# #8: after 3be8605 (the loop's non-blocking streams): dense curly then straight hair at beta 1
# and 5, k 1 2 4, then the online loop's GPU timeline (profile_neural.py, curly, k 1, ahead 0
# and 2) (~7 min).
source benchmarks/gpu/jobs/site.sh
hair="python -m benchmarks.hair_neural --device cuda:0 --ref-spp 2048 --pt-spp 16 64 256 --neural-spp 64 256 --reps 1 --nrc-betas --betas 1 5"
bash benchmarks/gpu/job.sh \
  "date -u +%T; timeout 170 $hair --scenes hair_dense_curly --samples-per-iteration 1 2 4" \
  "date -u +%T; timeout 170 $hair --scenes hair_dense --samples-per-iteration 1 2 4" \
  "date -u +%T; timeout 120 python benchmarks/gpu/jobs/profile_neural.py hair_dense_curly 32 1 0 2; date -u +%T"
