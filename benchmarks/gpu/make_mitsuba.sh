#!/usr/bin/env bash
# Packs Mitsuba 3's cp312 wheel (and drjit) for the GPU machine, with only the cuda_ad_rgb and
# scalar_rgb variants (about 34 MB), into the git-ignored .gpu2/mitsuba.tar.xz that
# jobs/m_mitsuba.sh unpacks. Run from the project's root (needs PyPI; about a minute).
set -euo pipefail
version="${1:-3.9.1}"
tmp="$(mktemp -d)"
python3 -m pip download -q --only-binary=:all: --python-version 3.12 --implementation cp \
  --platform manylinux_2_28_x86_64 --platform manylinux_2_27_x86_64 --platform manylinux_2_17_x86_64 \
  --platform manylinux2014_x86_64 "mitsuba==$version" -d "$tmp/whl"
mkdir -p "$tmp/site"
for w in "$tmp"/whl/*.whl; do (cd "$tmp/site" && python3 -m zipfile -e "$w" .); done
cd "$tmp/site/mitsuba"
for so in cuda_ad_* llvm_ad_* scalar_*; do
  case "$so" in cuda_ad_rgb.*|scalar_rgb.*) ;; *) rm -f "$so" ;; esac
done
rm -rf include cmake
cd - > /dev/null
mkdir -p .gpu2
tar -C "$tmp/site" -cf - . | xz -6 -T2 > .gpu2/mitsuba.tar.xz
grep -qxF /.gpu2/ .git/info/exclude 2>/dev/null || echo /.gpu2/ >> .git/info/exclude
rm -rf "$tmp"
ls -l .gpu2/mitsuba.tar.xz
