# Call A (carry .gpu0 .gpuc): bundle part 0 and the precompiled kernel cache.
mkdir -p /tmp/parts /tmp/warpcache && cp .gpu0/part0 /tmp/parts/ && xz -d < .gpuc/cache.tar.xz | tar x -C /tmp/warpcache
ls /tmp/warpcache/*/ | wc -l && nvidia-smi --query-gpu=name --format=csv
