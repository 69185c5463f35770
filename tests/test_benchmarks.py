"""The benchmark harness: metrics on known inputs, and the quick mode CI keeps working."""

import json

import numpy as np

from benchmarks.hair_cpu_cuda import compare
from benchmarks.metrics import bias, mse, rel_mse
from benchmarks.report import pt_error_at, pt_time_for


def test_metrics_on_known_values():
    ref = np.full((2, 2, 3), 0.1)
    x = ref + 0.1
    assert np.isclose(mse(x, ref), 0.01)
    assert np.isclose(rel_mse(x, ref), 0.01 / (0.01 + 1e-2))
    assert np.isclose(bias(x, ref), 1.0)
    assert bias(ref, ref) == 0.0


def test_cpu_cuda_comparison_on_known_images():
    a = np.random.default_rng(0).uniform(0.1, 1.0, (4, 5, 4))
    b = a.copy()
    b[0, 0, :3] *= 1.01  # one pixel of 20 off by 1 %
    r = compare(a, b)
    assert np.allclose(r["relative_difference"], 0.01 * a[0, 0, :3] / 20 / a[..., :3].mean((0, 1)))
    assert np.isclose(r["pixels_within_1e-3"], 19 / 20) and r["non_finite"] == 0
    b[1, 1, 0] = np.nan
    assert compare(a, b)["non_finite"] == 1


def test_equal_time_and_equal_error_follow_the_pt_curve():
    rows = [{"method": "pt", "seconds": t, "relmse": 1.0 / t} for t in (1.0, 2.0, 4.0)]
    assert np.isclose(pt_error_at(rows, 2.0), 0.5)
    assert np.isclose(pt_error_at(rows, 8.0), 0.125)  # extrapolated with slope -1
    assert np.isclose(pt_time_for(rows, 0.25), 4.0)
    assert np.isclose(pt_time_for(rows, 0.0625), 16.0)


def test_quick_mode_writes_results_tables_and_stages(tmp_path):
    from benchmarks.run import main

    record = main(["--quick", "--out", str(tmp_path)])
    saved = json.loads((tmp_path / "harness_quick_cpu.json").read_text())
    assert saved["device"] == "cpu" and saved["commit"] and saved["date"]
    rows = saved["scenes"]["lambert_rect.usda"]["rows"]
    assert [r["spp"] for r in rows if r["method"] == "pt"] == [1, 4]
    assert all(np.isfinite(r["relmse"]) and r["seconds"] > 0 and r["stages"] for r in rows)
    pt = [r for r in rows if r["method"] == "pt"]
    assert all("path_trace" in r["stages"] for r in pt)
    # More samples, less error: the harness measures what it claims to.
    assert pt[1]["relmse"] < pt[0]["relmse"]
    md = (tmp_path / "RESULTS.md").read_text()
    assert "harness-quick-cpu:begin" in md and "| pt | 4 |" in md
    assert record["scenes"]
