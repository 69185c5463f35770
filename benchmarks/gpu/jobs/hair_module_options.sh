# #7, ~5 min: the megakernel frame (100k strands, 1024^2, 256 spp, reps 2) under Warp module
# options of the hair_pt kernel (occupancy.WARP_PBR_KERNEL_OPTIONS): none (as shipped),
# max_unroll=1 (the BSDF's lobe loops not unrolled: a smaller kernel, which Nsight found waiting
# on instruction fetch), fast_math=1, both; then none again. Carry the kernel cache (.gpuc) with
# every variant precompiled. Records: results/hair_pt_cuda0_opt_<name>.json and
# results/hair_furnace_cuda0_opt_<name>.json (the furnace under fast_math and without).
source benchmarks/gpu/jobs/site.sh
declare -A opts=([base]="" [unroll1]="hair_pt:max_unroll=1" [fast]="hair_pt:fast_math=1"
                 [both]="hair_pt:max_unroll=1;hair_pt:fast_math=1" [base2]="")
jobs=()
for t in base unroll1 fast both base2; do
  jobs+=("WARP_PBR_KERNEL_OPTIONS='${opts[$t]}' timeout 110 python -m benchmarks.hair_pt --device cuda:0 --sections frame --reps 2 --tag opt_$t")
done
for t in fast base; do  # accuracy under fast_math: the furnace converges to 1 (benchmarks/hair_furnace.py)
  jobs+=("WARP_PBR_KERNEL_OPTIONS='${opts[$t]}' timeout 60 python -m benchmarks.hair_furnace --device cuda:0 --resolution 256 192 --spp 64 --tag opt_$t")
done
bash benchmarks/gpu/job.sh "${jobs[@]}"
