# #8 / #9: hair-neural at beta 1, 5, 13 against hair-pt and Mitsuba's path tracer on hair_dense_curly (~6 min).
source benchmarks/gpu/jobs/site.sh
WARP_PBR_MITSUBA_VARIANT=cuda_ad_rgb bash benchmarks/gpu/job.sh "timeout 560 python -m benchmarks.hair_neural --device cuda:0 --scenes hair_dense_curly --ref-spp 4096 --pt-spp 16 64 256 --neural-spp 16 64 256 --betas 1 5 13 --nrc-betas --samples-per-iteration 1 4 --reps 2 --peer-spp 16 64 256"
