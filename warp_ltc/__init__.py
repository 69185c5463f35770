"""Analytic direct lighting with Linearly Transformed Cosines, and its reference path tracer."""
