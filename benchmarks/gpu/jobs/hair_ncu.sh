# #7, ~2 min: Nsight Compute on the shipped hair_pt megakernel (fast_math, cap 80): one 512^2
# 16-spp launch of the 100k-strand frame. Report: $OUT/hair_pt_ncu.txt. Carry .gpuc.
source benchmarks/gpu/jobs/site.sh
export PYTHONPATH=/tmp/site:$PWD WARP_CACHE_PATH=/tmp/warpcache
nvidia-smi --query-gpu=name --format=csv | tee "$OUT/gpu.txt"
timeout 240 /usr/local/cuda/bin/ncu --kernel-name regex:hair_pt_kernel --launch-skip 1 --launch-count 1 \
  --section SpeedOfLight --section Occupancy --section WarpStateStats --section MemoryWorkloadAnalysis \
  --section InstructionStats --section SchedulerStats --section LaunchStats -o "$OUT/prof" \
  python -m benchmarks.hair_pt --device cuda:0 --sections frame --reps 1 --resolution 512 512 --spp 16 --tag ncu > "$OUT/ncu_run.txt" 2>&1
tail -5 "$OUT/ncu_run.txt"
/usr/local/cuda/bin/ncu --import "$OUT/prof.ncu-rep" --page details > "$OUT/hair_pt_ncu.txt" 2>&1; rm -f "$OUT/prof.ncu-rep"
grep -E "Duration|Warp Cycles Per Issued|Active Warps|Achieved Occupancy|Stall|Registers|Local|Issue Slots|Instruction Cache" "$OUT/hair_pt_ncu.txt" | head -40
