# Sourced by the first call B (carry .gpu1): warp-lang, usd-core and OpenEXR into /tmp/site.
[ -d /tmp/site/warp ] || { mkdir -p /tmp/site && cat /tmp/parts/part0 .gpu1/part1 | xz -d | tar x -C /tmp/site; }
: "${WARP_PBR_COMMIT:?set WARP_PBR_COMMIT to the commit being measured}"
