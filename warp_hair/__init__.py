"""Hair: Chiang et al. 2016 BSDF (bsdf, lobes), curve geometry (curves), procedural hair (generate)."""

from .curves import CurveBVH, CurveGeometry, CurveHit, Segments, curves_to_segments, split_long_segments
from .curve_traversal import curves_any_hit, curves_closest_hit

from .bsdf import (
    HAIR_DEFAULTS, HairBSDF, HairMaterial, HairSample, hair_bsdf_eval, hair_bsdf_eval_pdf,
    hair_bsdf_pdf, hair_bsdf_sample, hair_bsdf_setup, hair_frame, hair_material,
    sigma_a_from_concentration, sigma_a_from_reflectance,
)

__all__ = [
    "CurveBVH", "CurveGeometry", "CurveHit", "Segments", "curves_any_hit", "curves_closest_hit", "curves_to_segments", "split_long_segments",
    "HAIR_DEFAULTS", "HairBSDF", "HairMaterial", "HairSample", "hair_bsdf_eval", "hair_bsdf_eval_pdf",
    "hair_bsdf_pdf", "hair_bsdf_sample", "hair_bsdf_setup", "hair_frame", "hair_material",
    "sigma_a_from_concentration", "sigma_a_from_reflectance",
]
