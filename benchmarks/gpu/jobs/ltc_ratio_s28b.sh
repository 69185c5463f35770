# ~4 min: the plain LTC's frame (--no-ltc-ratio) on one H100, three codes side by side: this tree
# (ltc_ratio compiled out of the plain kernel, 1bed10c), 0c52ac8 (compiled in, a runtime switch)
# and 20d2596 (before ltc_ratio existed: 4.759 ms on 2026-12-13). Rows: this tree, 0c52ac8,
# 20d2596, this tree again. The older trees travel as .base/ltc.tar.xz (git-ignored):
#   for c in 20d2596:c20 0c52ac8:head; do git worktree add /tmp/w ${c%:*}; mkdir -p /tmp/ltc/${c#*:};
#   (cd /tmp/w && git ls-files | grep -v ^benchmarks/results/ | tar cf - -T -) | tar xf - -C /tmp/ltc/${c#*:};
#   git worktree remove /tmp/w; done; tar -C /tmp -cf - ltc | xz -6 > .base/ltc.tar.xz
# Call A (carry .gpu0 .gpuc, the LTC kernels only: the carry limit): bash benchmarks/gpu/jobs/a_unpack.sh
# Call B (carry .gpu1 .base): xz -d < .base/ltc.tar.xz | tar x -C /tmp && export WARP_PBR_COMMIT=<commit> && bash benchmarks/gpu/jobs/ltc_ratio_s28b.sh > /dev/null 2>&1; grep -E "^==|rect|1920x1080" $OUT/log.txt
source benchmarks/gpu/jobs/site.sh
f="timeout 200 python -m benchmarks.ltc_throughput --device cuda:0"
old() { echo "cd /tmp/ltc/$1 && export WARP_PBR_COMMIT=$2 PYTHONPATH=/tmp/site:/tmp/ltc/$1 && $f; cp benchmarks/results/ltc_throughput_cuda0.json \$OUT/results/ltc_throughput_cuda0_$2.json"; }
new() { echo "$f; cp benchmarks/results/ltc_throughput_cuda0.json \$OUT/results/ltc_throughput_cuda0_${WARP_PBR_COMMIT}_$1.json"; }
bash benchmarks/gpu/job.sh "$(new a)" "$(old head 0c52ac8)" "$(old c20 20d2596)" "$(new b)"
cd "$OUT" && tar cf records.tar results && rm -rf results
