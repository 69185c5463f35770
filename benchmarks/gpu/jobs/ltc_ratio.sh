# warp_ltc.ltc_ratio on a GPU, one call B of about 4 minutes: LTC throughput with the correction
# and without (interleaved), ltc-shadow's equal time on both shadow scenes (default.usda's images
# back in $OUT/images), and the 1080p frame with its stage split (rows with and without).
# Precompile: `--only shading msaa camera_launch ltc_shadow outline_emission pt_kernel
# warp_ltc.tables warp.utils benchmarks.ltc_throughput`.
source benchmarks/gpu/jobs/site.sh
bash benchmarks/gpu/job.sh \
  "date -u +%T; timeout 120 python -m benchmarks.ltc_throughput --device cuda:0" \
  "date -u +%T; timeout 150 python -m benchmarks.ltc_shadow --device cuda:0 --sections equal_time --scenes default.usda shadow_box.usda --reps 3 --tag ratio --save-images $OUT/images" \
  "date -u +%T; timeout 150 python -m benchmarks.ltc_shadow --device cuda:0 --sections frame --tag ratio_frame; date -u +%T"
