# #7, ~6 min: the megakernel frame (100k strands, 1024^2, 256 spp, reps 2) of this tree (the
# base) against session 25's switches, run from /tmp/exp (this tree with the experiment's
# warp_hair/curves.py and path_vertex.py laid over it): vector loads of node and segment
# records, slab tests in FMA form, both, register caps 72 / 88, and a diagnostic that skips the
# mesh for rays leaving a fibre (wrong images: it times the mesh queries' share).
# Call A (carry .gpu0 .gpuc .base): bash benchmarks/gpu/jobs/a_unpack.sh && mkdir -p /tmp/exp
#   && cp -r . /tmp/exp/ && cp .base/exp/*.py /tmp/exp/warp_hair/
source benchmarks/gpu/jobs/site.sh
f="python -m benchmarks.hair_pt --device cuda:0 --sections frame --reps 2"
exp() {  # tag env...: run the frame in /tmp/exp and bring its record back
  echo "cd /tmp/exp && ${@:2} WARP_PBR_COMMIT=${EXP_COMMIT:?set EXP_COMMIT} PYTHONPATH=/tmp/site:/tmp/exp timeout 100 $f --tag $1; cp benchmarks/results/hair_pt_cuda0_$1.json \$OUT/results/"
}
bash benchmarks/gpu/job.sh "timeout 100 $f --tag s25_base1" \
  "$(exp s25_vec WARP_PBR_VEC_LOADS=1)" \
  "$(exp s25_fma WARP_PBR_FMA_SLAB=1)" \
  "$(exp s25_vecfma WARP_PBR_VEC_LOADS=1 WARP_PBR_FMA_SLAB=1)" \
  "$(exp s25_nomesh WARP_PBR_DIAG_NO_MESH=1)" \
  "WARP_PBR_MAX_REGISTERS=hair_pt=72 timeout 100 $f --tag s25_cap72" \
  "WARP_PBR_MAX_REGISTERS=hair_pt=88 timeout 100 $f --tag s25_cap88" \
  "timeout 100 $f --tag s25_base2" \
  "$(exp s25_vecfma2 WARP_PBR_VEC_LOADS=1 WARP_PBR_FMA_SLAB=1)" \
  "cd /tmp/exp && WARP_PBR_VEC_LOADS=1 WARP_PBR_FMA_SLAB=1 PYTHONPATH=/tmp/site:/tmp/exp timeout 100 python -m pytest -q -x tests/test_curves.py -k 'cuda' 2>&1 | tail -n 5"
