# #8 / #7: after 3be8605 (the loop's non-blocking streams): dense curly hair at beta 1 and 5, k 1 2
# 4, straight at k 1 4, then the hair-pt tracers on 100k strands (~9 min; each step's record is
# kept if a later one is cut off). profile_neural.py (the loop's GPU timeline) is left for a call
# of its own.
source benchmarks/gpu/jobs/site.sh
hair="python -m benchmarks.hair_neural --device cuda:0 --ref-spp 2048 --pt-spp 16 64 256 --neural-spp 64 256 --reps 1 --nrc-betas --betas 1 5"
bash benchmarks/gpu/job.sh \
  "date -u +%T; timeout 170 $hair --scenes hair_dense_curly --samples-per-iteration 1 2 4" \
  "date -u +%T; timeout 140 $hair --scenes hair_dense --samples-per-iteration 1 4" \
  "date -u +%T; timeout 230 python -m benchmarks.hair_pt --device cuda:0 --sections secondary frame --reps 3 --tracers megakernel wavefront wavefront-fused; date -u +%T"
