"""The small version of benchmarks.stress: 1e5 queries per section, fixed seed."""

from benchmarks.stress import main


def test_stress_quick_has_no_nan_and_bounded_errors():
    r = main(["--quick", "--device", "cpu"])
    poly = r["polygons"]
    assert poly["nan_or_inf"] == 0
    # float32 against the float64 instantiation of the same generic code on the same inputs,
    # errors relative above FF = 0.01; and the float64 code against the independent formula.
    assert poly["p99_scaled_error"] < 1e-4 and poly["p99_9_scaled_error"] < 1e-3
    assert poly["vs_independent_formula"]["p99_9_scaled_error"] < 1e-3
    assert poly["float64_kernel_vs_independent_formula"]["max_scaled_error"] < 1e-5  # measured 7e-7
    # Whole-hemisphere flips need a transformed edge within float32 rounding of the shading
    # point (near-singular M^-1); measured 1 in 1e5 with this seed.
    assert poly["count_error_over_0.1"] <= 5
    assert r["hair_bsdf"]["bad_results"] == 0
    assert r["ltc_tables"]["non_finite"] == 0 and r["ltc_tables"]["singular"] == 0
    rat = r["ltc_ratio"]
    assert rat["non_finite"] == 0 and rat["factor_out_of_range"] == 0 and rat["corrected"] > 0.1 * rat["queries"]
    vis = r["visibility"]
    assert vis["nan_inf_or_negative"] == 0 and vis["visible_exceeds_unshadowed"] == 0
    assert set(vis["flag_counts"]) <= {0, 4}  # only the documented straddling fallback fires
