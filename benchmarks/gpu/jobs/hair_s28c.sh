# #7, ~2 min: accuracy of main's CUDA hair-pt after session 28's changes. The hair furnace
# (every pixel converges to 1) and the four bundled hair scenes at 64 x 64, 256 spp, written as EXR
# for a comparison with the same renders on the CPU (benchmarks/hair_cpu_cuda.py reads both).
# Call A: bash benchmarks/gpu/jobs/a_unpack.sh (carry .gpu0 .gpuc). Call B (carry .gpu1):
#   export WARP_PBR_COMMIT=<commit> && bash benchmarks/gpu/jobs/hair_s28c.sh > /dev/null 2>&1; grep -E "^==|furnace|rays|Error" $OUT/log.txt
source benchmarks/gpu/jobs/site.sh
r="timeout 120 python -m usd_scenes.cli --method hair-pt --device cuda:0 --resolution 64 64 --spp 256 --no-progress --json"
bash benchmarks/gpu/job.sh \
  "timeout 150 python -m benchmarks.hair_furnace --device cuda:0 --resolution 256 192 --spp 64 --tag s28c" \
  "$r usd_scenes/data/hair_small.usda -o \$OUT/hair_small_cuda.exr" \
  "$r usd_scenes/data/hair_medium.usda -o \$OUT/hair_medium_cuda.exr" \
  "$r usd_scenes/data/hair_dense.usda -o \$OUT/hair_dense_cuda.exr" \
  "$r usd_scenes/data/hair_dense_curly.usda -o \$OUT/hair_dense_curly_cuda.exr"
cd "$OUT" && rm -f *.png && tar cf records.tar results && rm -rf results
