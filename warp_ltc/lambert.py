"""Lambertian diffuse reflection: eval (without the cosine), cosine sampling, pdf."""

import warp as wp

from .sampling import sample_cosine_hemisphere


@wp.func
def lambert_eval(wo: wp.vec3, wi: wp.vec3) -> float:
    if wo[2] <= 0.0 or wi[2] <= 0.0:
        return 0.0
    return 1.0 / wp.pi


@wp.func
def lambert_sample(u1: float, u2: float) -> wp.vec3:
    return sample_cosine_hemisphere(u1, u2)


@wp.func
def lambert_pdf(wo: wp.vec3, wi: wp.vec3) -> float:
    if wo[2] <= 0.0 or wi[2] <= 0.0:
        return 0.0
    return wi[2] / wp.pi
