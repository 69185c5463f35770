# #8 / #9 / #7: the straight dense hair as train_ahead_curly.sh, then the hair-pt tracers (~8 min).
source benchmarks/gpu/jobs/site.sh
hair="python -m benchmarks.hair_neural --device cuda:0 --ref-spp 2048 --pt-spp 16 64 256 --neural-spp 64 256 --reps 1 --scenes hair_dense --nrc-betas"
WARP_PBR_MITSUBA_VARIANT=cuda_ad_rgb bash benchmarks/gpu/job.sh \
  "date -u +%T; timeout 250 $hair --betas 1 5 --samples-per-iteration 1 4 --peer-spp 64 256 1024" \
  "date -u +%T; timeout 280 python -m benchmarks.hair_pt --device cuda:0 --sections secondary frame --reps 3 --tracers megakernel wavefront wavefront-fused; date -u +%T"
