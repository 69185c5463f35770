# ~3 min: LTC throughput on the H100 with the ltc_ratio correction (the default; isotropic lobes
# take the centre point alone since 4fe8a5c, never timed on a GPU) and without, interleaved.
# Call A: bash benchmarks/gpu/jobs/a_unpack.sh (carry .gpu0 .gpuc). Call B (carry .gpu1):
#   export WARP_PBR_COMMIT=<commit> && bash benchmarks/gpu/jobs/ltc_ratio_s28.sh > /dev/null 2>&1; grep -vi warn $OUT/log.txt | tail -n 25
source benchmarks/gpu/jobs/site.sh
bash benchmarks/gpu/job.sh "timeout 400 python -m benchmarks.ltc_throughput --device cuda:0"
cd "$OUT" && tar cf records.tar results && rm -rf results
