# #7, ~3 min: where the lean traversal's megakernel (branch lean-s27 in /tmp/lean, see hair_s27.sh)
# spends its cycles, per SASS instruction (Nsight Compute's source counters: warp stall samples),
# on one 512^2 16-spp launch; then its register caps 64 and 80 against 72 on the full frame.
# Outputs: $OUT/ncu_details.txt, $OUT/ncu_sass.csv.xz (instruction-level), $OUT/log.txt.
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
