# #7, ~3 min: the 1024^2 256-spp megakernel frame (100k strands, reps 2) of the shared-call-site
# path vertex (HEAD) against eca32ec (fast_math, cap 80), alternating, two rounds; then the CUDA
# furnace on HEAD. Carry .base (git archive eca32ec) and the kernel cache of both (.gpuc).
source benchmarks/gpu/jobs/site.sh
mkdir -p /tmp/base && [ -f /tmp/base/pyproject.toml ] || xz -d < .base/base.tar.xz | tar x -C /tmp/base
f="python -m benchmarks.hair_pt --device cuda:0 --sections frame --reps 2"
jobs=()
for r in 1 2; do
  jobs+=("cd /tmp/base && WARP_PBR_COMMIT=eca32ec PYTHONPATH=/tmp/site:/tmp/base timeout 80 $f --tag vab_base$r; cp /tmp/base/benchmarks/results/hair_pt_cuda0_vab_base$r.json \$OUT/results/")
  jobs+=("timeout 80 $f --tag vab_new$r")
done
jobs+=("timeout 60 python -m benchmarks.hair_furnace --device cuda:0 --resolution 256 192 --spp 64 --tag vab_new")
bash benchmarks/gpu/job.sh "${jobs[@]}"
