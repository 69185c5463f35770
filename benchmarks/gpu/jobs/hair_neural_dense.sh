# #8 / #9: both bundled dense scenes in one call (~6 min), one repetition per point: hair-neural
# at beta 1, 5, 13 (1 and 4 samples per iteration) against hair-pt and Mitsuba's path tracer.
source benchmarks/gpu/jobs/site.sh
WARP_PBR_MITSUBA_VARIANT=cuda_ad_rgb bash benchmarks/gpu/job.sh "timeout 570 python -m benchmarks.hair_neural --device cuda:0 --scenes hair_dense_curly hair_dense --ref-spp 4096 --pt-spp 16 64 256 --neural-spp 16 64 256 --betas 1 5 13 --nrc-betas --samples-per-iteration 1 4 --reps 1 --peer-spp 16 64 256"
