# #7, ~3 min: the 1024^2 256-spp megakernel frame (100k strands, reps 2) with 256 (Warp's
# default), 128 and 64 threads per block (hair_pt:block_dim via WARP_PBR_KERNEL_OPTIONS: smaller
# blocks free their SM slots sooner when path lengths differ), then 256 again. Carry .gpuc.
source benchmarks/gpu/jobs/site.sh
f="python -m benchmarks.hair_pt --device cuda:0 --sections frame --reps 2"
bash benchmarks/gpu/job.sh "timeout 80 $f --tag block256" \
  "WARP_PBR_KERNEL_OPTIONS='hair_pt:block_dim=128' timeout 80 $f --tag block128" \
  "WARP_PBR_KERNEL_OPTIONS='hair_pt:block_dim=64' timeout 80 $f --tag block64" "timeout 80 $f --tag block256b"
