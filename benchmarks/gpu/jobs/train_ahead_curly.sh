# #8 / #9: training paths issued ahead (f3d0dcd, online.TrainAhead) on the bundled dense curly
# hair: beta 1 and 5 (linear output), k 1 2 4, Mitsuba cuda_ad_rgb beside it; then ahead 0 on
# the same machine for the ratio (~6 min).
source benchmarks/gpu/jobs/site.sh
hair="python -m benchmarks.hair_neural --device cuda:0 --ref-spp 2048 --pt-spp 16 64 256 --neural-spp 64 256 --reps 1 --scenes hair_dense_curly --nrc-betas"
WARP_PBR_MITSUBA_VARIANT=cuda_ad_rgb bash benchmarks/gpu/job.sh \
  "date -u +%T; timeout 300 $hair --betas 1 5 --samples-per-iteration 1 2 4 --peer-spp 64 256 1024" \
  "date -u +%T; timeout 150 $hair --betas 1 --samples-per-iteration 1 2 --train-ahead 0; date -u +%T"
