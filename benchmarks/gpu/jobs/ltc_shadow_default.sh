# #6, one call B of about 2 minutes: default.usda's equal-time MSE at 512 x 512 (the one-ray,
# multisampled-edges default among the grid variants) since the emitter-outline fix (309b853),
# then shadow_box as the check that nothing else moved. Needs the shading and msaa kernels in
# the carried cache: precompile with `--only shading msaa camera_launch ltc_shadow` (their
# compile is minutes each; see benchmarks/gpu/README.md). The default.usda images come back in
# $OUT/images for the error by region.
source benchmarks/gpu/jobs/site.sh
bash benchmarks/gpu/job.sh \
  "date -u +%T; timeout 100 python -m benchmarks.ltc_shadow --device cuda:0 --sections equal_time --scenes default.usda --reps 3 --tag default_emit --save-images $OUT/images" \
  "date -u +%T; timeout 100 python -m benchmarks.ltc_shadow --device cuda:0 --sections equal_time --scenes shadow_box.usda --reps 3 --tag shadow_box_emit; date -u +%T"
