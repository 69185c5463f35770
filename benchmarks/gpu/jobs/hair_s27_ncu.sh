# #7, ~3 min: where the lean traversal's megakernel (branch lean-s27 in /tmp/lean, see hair_s27.sh)
# spends its cycles, per SASS instruction (Nsight Compute's source counters: warp stall samples),
# on one 512^2 16-spp launch; then its register caps 64 and 80 against 72 on the full frame.
# Outputs: $OUT/ncu_details.txt, $OUT/ncu_sass.csv.xz (instruction-level), $OUT/log.txt.
# Call A (carry .gpu0 .gpuc .base):
#   bash benchmarks/gpu/jobs/a_unpack.sh && for v in lean wf q64l; do mkdir -p /tmp/$v && cp -r . /tmp/$v/ && cp -r .base/$v/. /tmp/$v/; done
source benchmarks/gpu/jobs/site.sh
export WARP_CACHE_PATH=/tmp/warpcache
cd /tmp/lean && export PYTHONPATH=/tmp/site:/tmp/lean WARP_PBR_COMMIT=lean-s27
nvidia-smi --query-gpu=name --format=csv | tee "$OUT/gpu.txt"
ncu=/usr/local/cuda/bin/ncu
timeout 200 $ncu --kernel-name regex:hair_pt_kernel --launch-skip 1 --launch-count 1 --import-source no \
  --section SpeedOfLight --section WarpStateStats --section SourceCounters --section SchedulerStats \
  --section MemoryWorkloadAnalysis --section Occupancy --section LaunchStats -o "$OUT/prof" \
  python -m benchmarks.hair_pt --device cuda:0 --sections frame --reps 1 --resolution 512 512 --spp 16 --tag ncu > "$OUT/ncu_run.txt" 2>&1
tail -3 "$OUT/ncu_run.txt" | tee -a "$OUT/log.txt"
$ncu --import "$OUT/prof.ncu-rep" --page details > "$OUT/ncu_details.txt" 2>&1
{ $ncu --import "$OUT/prof.ncu-rep" --page source --csv --print-source sass 2>&1 || $ncu --import "$OUT/prof.ncu-rep" --page source --csv 2>&1; } | xz -1 > "$OUT/ncu_sass.csv.xz"
ls -la "$OUT" | tee -a "$OUT/log.txt"; rm -f "$OUT/prof.ncu-rep"
f="timeout 100 python -m benchmarks.hair_pt --device cuda:0 --reps 2 --sections frame"
for cap in 72 64 80 72; do echo "== cap $cap" | tee -a "$OUT/log.txt"; WARP_PBR_MAX_REGISTERS=hair_pt=$cap $f --tag s27_lean_cap$cap 2>&1 | grep ^frame | tee -a "$OUT/log.txt"; done
# The wavefront tracers with fast_math (/tmp/wf: this tree with .base/wf's warp_hair/wavefront.py,
# switch WARP_PBR_WAVEFRONT_FAST_MATH), beside the megakernel, one process.
cd /tmp/wf && export PYTHONPATH=/tmp/site:/tmp/wf WARP_PBR_WAVEFRONT_FAST_MATH=1 && echo "== wavefront fast_math" | tee -a "$OUT/log.txt"
timeout 240 python -m benchmarks.hair_pt --device cuda:0 --reps 2 --sections frame --tracers megakernel wavefront wavefront-sorted --tag s27_wf_fast 2>&1 | grep -E "^frame|stage" | tee -a "$OUT/log.txt"
cp benchmarks/results/hair_pt_cuda0_s27_wf_fast.json "$OUT/"
# 64-byte nodes on the lean traversal (branch q64lean-s27 in /tmp/q64l): frame and CUDA tests.
cd /tmp/q64l && export PYTHONPATH=/tmp/site:/tmp/q64l WARP_PBR_COMMIT=q64lean-s27 && unset WARP_PBR_WAVEFRONT_FAST_MATH
echo "== q64l" | tee -a "$OUT/log.txt"
timeout 100 python -m benchmarks.hair_pt --device cuda:0 --reps 2 --sections frame --tag s27_q64l 2>&1 | grep ^frame | tee -a "$OUT/log.txt"
timeout 100 python -m pytest -q -p no:cacheprovider tests/test_curves.py -k cuda 2>&1 | tail -n 2 | tee -a "$OUT/log.txt"
cd /tmp/lean && export PYTHONPATH=/tmp/site:/tmp/lean WARP_PBR_COMMIT=lean-s27 && echo "== lean again" | tee -a "$OUT/log.txt"
timeout 100 python -m benchmarks.hair_pt --device cuda:0 --reps 2 --sections frame --tag s27_lean3 2>&1 | grep ^frame | tee -a "$OUT/log.txt"
