# #7, ~4 min: main (5f68eea: closest-hit fibres first, interleaved segment records) on the H100,
# the figure the target names: the frame three times at the default 64 paths per launch, once
# with the whole frame in one launch, the isolated rays, and the CUDA curve and hair-PT tests.
# Call A: bash benchmarks/gpu/jobs/a_unpack.sh (carry .gpu0 .gpuc). Call B (carry .gpu1):
#   export WARP_PBR_COMMIT=<commit> && bash benchmarks/gpu/jobs/hair_s28b.sh > /dev/null 2>&1; grep -E "^==|^frame|^secondary|passed|failed" $OUT/log.txt
source benchmarks/gpu/jobs/site.sh
f="timeout 100 python -m benchmarks.hair_pt --device cuda:0 --reps 3 --sections"
bash benchmarks/gpu/job.sh "$f frame --tag s28b_main1" "$f frame --tag s28b_main2" \
  "$f frame --samples-per-launch 256 --tag s28b_spl256" "$f frame --tag s28b_main3" \
  "$f secondary --tag s28b_sec" \
  "timeout 150 python -m pytest -q -p no:cacheprovider tests/test_curves.py tests/test_hair_pt.py -k cuda 2>&1 | tail -n 2"
cd "$OUT" && tar cf records.tar results && rm -rf results
