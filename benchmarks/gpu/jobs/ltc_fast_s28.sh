# ~5 min, run once at 9cc05b8, where `ltc` had CUDA fast_math by default (occupancy.OPTIONS["ltc"],
# reverted in f757bd4; now WARP_PBR_KERNEL_OPTIONS=ltc:fast_math=1 on the throughput row): every
# throughput row; the numerical stress sections whose code the `ltc` kernel runs (polygons, tables, ltc_ratio)
# at 10^6 queries without and with fast_math; default.usda by `ltc` at its default
# sampling (edge pixels multisampled), 160 x 90, as an EXR for a comparison with the CPU's.
# Call A (carry .gpu0 .gpuc: the s28f kernels): bash benchmarks/gpu/jobs/a_unpack.sh
# Call B (carry .gpu1): export WARP_PBR_COMMIT=<commit> && bash benchmarks/gpu/jobs/ltc_fast_s28.sh > /dev/null 2>&1; grep -E "^==|ms |1920x1080|^[a-z_]+ \{|rror" $OUT/log.txt
source benchmarks/gpu/jobs/site.sh
s="timeout 150 python -m benchmarks.stress --device cuda:0 --queries 1000000 --sections polygons ltc_tables ltc_ratio"
bash benchmarks/gpu/job.sh "timeout 150 python -m benchmarks.ltc_throughput --device cuda:0 --tag s28f" "$s" "$s --fast-math" \
  "timeout 120 python -m usd_scenes.cli usd_scenes/data/default.usda --method ltc --device cuda:0 --resolution 160 90 --no-progress --no-preview -o \$OUT/default_ltc_160.exr"
cd "$OUT" && tar cf records.tar results && rm -rf results
