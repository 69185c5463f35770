"""Hair: Chiang et al. 2016 BSDF (bsdf, lobes), curve geometry (curves), procedural hair (generate)."""

from .bsdf import (
    HAIR_DEFAULTS, HairBSDF, HairMaterial, HairSample, hair_bsdf_eval, hair_bsdf_eval_pdf,
    hair_bsdf_pdf, hair_bsdf_sample, hair_bsdf_setup, hair_frame, hair_material,
    sigma_a_from_concentration, sigma_a_from_reflectance,
)

__all__ = [
    "HAIR_DEFAULTS", "HairBSDF", "HairMaterial", "HairSample", "hair_bsdf_eval", "hair_bsdf_eval_pdf",
    "hair_bsdf_pdf", "hair_bsdf_sample", "hair_bsdf_setup", "hair_frame", "hair_material",
    "sigma_a_from_concentration", "sigma_a_from_reflectance",
]
