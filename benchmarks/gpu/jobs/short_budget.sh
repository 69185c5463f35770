# For a session with under 10 device minutes: what #6, #8 and #9 still lack, in one call B (~7 min,
# cut off by the budget from the end). #6 first (default.usda's equal-time MSE with the one-ray
# variant, 1 min), then #8 / #9 on the bundled dense scenes: the beta 13 curve and Mitsuba's
# cuda_ad_rgb path tracer beside beta 1, curly first (its 3x was the narrow one). One process per
# scene, so that a record survives a cut-off.
source benchmarks/gpu/jobs/site.sh
hair="python -m benchmarks.hair_neural --device cuda:0 --ref-spp 2048 --pt-spp 16 64 256 --neural-spp 64 256 --betas 1 13 --nrc-betas --samples-per-iteration 1 4 --reps 1 --peer-spp 16 64 256"
WARP_PBR_MITSUBA_VARIANT=cuda_ad_rgb bash benchmarks/gpu/job.sh \
  "date -u +%T; timeout 80 python -m benchmarks.ltc_shadow --device cuda:0 --sections equal_time --scenes default.usda --reps 3 --tag default_1ray" \
  "date -u +%T; timeout 175 $hair --scenes hair_dense_curly" "date -u +%T; timeout 175 $hair --scenes hair_dense; date -u +%T"
