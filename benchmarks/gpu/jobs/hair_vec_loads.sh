# Ran on 2026-12-22 at 9124440 (RESULTS.md); the vector loads were reverted after it, so on a later tree both sides are scalar.
# #7, ~4.5 min (at most 540 s): vectorised node / segment loads (this tree) against the scalar loads before them
# (.gpuab/curves.py, carried: the previous commit's warp_hair/curves.py), each with rays leaving a
# fibre started from the leaf (1) and the root (0); new, base, new in turn ($RUNS), each process
# alone on the GPU. 100k strands, 1024^2, 256 spp. Records are tagged vec_new* / vec_base*.
source benchmarks/gpu/jobs/site.sh
cp warp_hair/curves.py /tmp/new_curves.py
hp="python -m benchmarks.hair_pt --device cuda:0"
new="cp /tmp/new_curves.py warp_hair/curves.py"
base="cp .gpuab/curves.py warp_hair/curves.py"
jobs=()
for r in ${RUNS:-new base new2}; do  # RUNS="new base" when the device time is short
  v=${r%2}
  jobs+=("${!v} && timeout 180 $hp --sections secondary frame --reps 2 --from-leaf 1 0 --tag vec_$r")
done
bash benchmarks/gpu/job.sh "${jobs[@]}"
