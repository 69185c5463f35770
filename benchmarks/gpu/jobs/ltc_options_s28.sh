# ~4 min: the plain and ratio-corrected 16-rect 1080p frames (iso and aniso) under kernel options
# never timed for `ltc`: CUDA fast_math, register caps 96 and 80 (128 ships); main first and last.
# Then default.usda by `ltc` at 64 x 36, one ray a pixel, with and without ltc_ratio, with and
# without fast_math, as EXRs for a comparison with the CPU's images (exact math).
# Call A (carry .gpu0 .gpuc: the s28opt kernels): bash benchmarks/gpu/jobs/a_unpack.sh
# Call B (carry .gpu1): export WARP_PBR_COMMIT=<commit> && bash benchmarks/gpu/jobs/ltc_options_s28.sh > /dev/null 2>&1; grep -E "^==|rect|1920x1080" $OUT/log.txt
source benchmarks/gpu/jobs/site.sh
f="timeout 120 python -m benchmarks.ltc_throughput --device cuda:0 --lights rect"
r="timeout 120 python -m usd_scenes.cli usd_scenes/data/default.usda --method ltc --device cuda:0 --resolution 64 36 --spp 1 --no-progress --no-preview"
fm="WARP_PBR_KERNEL_OPTIONS=ltc:fast_math=1"
bash benchmarks/gpu/job.sh "$f --tag s28o_base_a" "$fm $f --tag s28o_fast" \
  "WARP_PBR_MAX_REGISTERS=ltc=96 $f --tag s28o_cap96" "WARP_PBR_MAX_REGISTERS=ltc=80 $f --tag s28o_cap80" \
  "$f --tag s28o_base_b" \
  "$r -o \$OUT/ltc_ratio.exr" "$r --no-ltc-ratio -o \$OUT/ltc_plain.exr" \
  "$fm $r -o \$OUT/ltc_ratio_fast.exr" "$fm $r --no-ltc-ratio -o \$OUT/ltc_plain_fast.exr"
cd "$OUT" && tar cf records.tar results && rm -rf results
