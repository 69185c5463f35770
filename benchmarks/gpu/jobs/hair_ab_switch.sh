# #7, ~5 min: the megakernel frame (100k strands, 1024^2, 256 spp, reps 2) of several trees in
# turn, each process alone on the GPU: c8e581b (the fastest traversal measured before the
# from-leaf start, 8.36 s on an H200), t2 = HEAD with scalar loads and the from-leaf climb
# compiled out on CUDA, t3 = HEAD with vector loads and the climb compiled out, head = HEAD
# (--from-leaf 1 0). Trees travel as .gpuab/<name>.tar.xz (git archive + the patched curves.py),
# their kernels in the carried cache. Records: results/hair_pt_cuda0_ab_<name><round>.json.
source benchmarks/gpu/jobs/site.sh
jobs=()
for r in 1 2; do
  for t in ${TREES:-c8 t2 head}; do
    extra=""; [ $t = head ] && extra="--from-leaf 1 0"
    cm=$WARP_PBR_COMMIT; [ $t = c8 ] && cm=c8e581b
    jobs+=("mkdir -p /tmp/ab/$t && { [ -f /tmp/ab/$t/pyproject.toml ] || xz -d < .gpuab/$t.tar.xz | tar x -C /tmp/ab/$t; } && cd /tmp/ab/$t && WARP_PBR_COMMIT=$cm PYTHONPATH=/tmp/site:/tmp/ab/$t timeout 150 python -m benchmarks.hair_pt --device cuda:0 --sections frame --reps 2 $extra --tag ab_$t$r; cp /tmp/ab/$t/benchmarks/results/hair_pt_cuda0_ab_$t$r.json \$OUT/results/")
  done
done
bash benchmarks/gpu/job.sh "${jobs[@]}"
