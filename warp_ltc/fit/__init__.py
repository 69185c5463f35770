"""Fitting of the LTC tables shipped in warp_ltc/data (run with `python -m warp_ltc.fit iso|aniso`).

Modules: grid.py (table parameterisations), progress.py (optional tqdm), targets.py (exact GGX lobe samples and
magnitude/Fresnel quadrature, as Warp kernels built from warp_ltc.ggx), ltc_torch.py (LTC
density, sampling and alignment in torch), isotropic.py, anisotropic.py, polygons.py (random
polygonal lights and float64 lobe integrals over them, shared with benchmarks/ltc_tables.py),
polygon_torch.py (the LTC polygon integral, differentiable), groundtruth.py (float64 numpy
references used by tests and benchmarks).
"""

# Bump whenever a change to the fitting code changes the tables' values.
FIT_VERSION = "1.7"
