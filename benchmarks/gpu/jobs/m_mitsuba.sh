# Its own call (carry .gpu2): Mitsuba's cuda_ad_rgb wheel, onto job.sh's PYTHONPATH.
mkdir -p /tmp/mit && xz -d < .gpu2/mitsuba.tar.xz | tar x -C /tmp/mit
