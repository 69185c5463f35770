"""hair-neural and hair-nrc: the network (warp_hair.online / nrc) over the hair path tracer
(warp_hair.neural_trace). One property per test; CPU, 16x16 images, one torch thread.
Compiling pathtrace + neural_trace costs ~30 s from a cold kernel cache; the rest ~20 s."""

from __future__ import annotations

import numpy as np
import pytest
import warp as wp

torch = pytest.importorskip("torch", reason="hair-neural needs torch")
torch.set_num_threads(1)

import usd_scenes  # noqa: E402
from usd_scenes.render import RenderOptions, render_with_stats  # noqa: E402
from warp_hair.bundled_scenes import load_bundled  # noqa: E402

DATA = usd_scenes.default_scene_path().rsplit("/", 1)[0]
RES = (16, 16)
# Small training batches so a 16x16 image trains: a quarter of the pixels every iteration.
SMALL = {"batch": 512, "warmup_records": 2048, "train_fraction": 0.25}


def _render(scene, method, spp, seed=0, beta=1, **extra):
    return render_with_stats(scene, method, RenderOptions(spp=spp, seed=seed, device="cpu", resolution=RES,
                                                          beta=beta, extra={**SMALL, **extra}))


@pytest.fixture(scope="module")
def furnace():
    return load_bundled("hair_furnace", 4.0)  # thicker fibres: more hair pixels at 16x16


@pytest.fixture(scope="module")
def small():
    return load_bundled("hair_small", 3.0)


def test01_energy_furnace_converges_to_one_and_to_hair_pt(furnace):
    """White furnace (sigma_a = 0 fibres, white head, dome of radiance 1): L = 1 exactly. At
    beta = 1, E carries ~55 % of L on hair pixels, so sigma must supply it. Bound: the mean over
    hair pixels is within 0.10 of 1 and of hair-pt (64 spp each), i.e. the network's mean error
    is below ~20 % of E. Why 0.10: hair-pt's standard error there is ~0.005, and seeds 0-2 gave
    0.990, 1.067, 1.058 (CPU, 2026-12-13): the remaining bias is the network's, from ~50
    training steps of 64 records; the bound fails loudly if sigma is dropped (0.45 off) or
    counted twice."""
    ref, st_pt = _render(furnace, "hair-pt", 64, seed=1)
    hair = st_pt["_hair_coverage"] > 0.5
    img, st = _render(furnace, "hair-neural", 64, seed=0, beta=1)
    assert hair.sum() >= 30
    assert st["_sigma"][hair].mean() > 0.4 * img[hair].mean()  # the network carries E, not L' alone
    assert abs(img[hair].mean() - 1.0) < 0.10, img[hair].mean()
    assert abs(img[hair].mean() - ref[hair].mean()) < 0.10
    assert abs(img.mean() - 1.0) < 0.05 and st["nonfinite_targets"] == 0


def test02_deterministic_with_a_seed_on_cpu(small):
    a, sa = _render(small, "hair-neural", 4, seed=3)
    b, sb = _render(small, "hair-neural", 4, seed=3)
    c, _ = _render(small, "hair-neural", 4, seed=4)
    assert np.array_equal(a, b) and sa["losses"] == sb["losses"] and not np.array_equal(a, c)


def test03_large_beta_is_hair_pt_exactly(small):
    """beta >= depth: E = 0, so the method is hair-pt itself (same seed, same image)."""
    ref, _ = _render(small, "hair-pt", 4, seed=5, beta=100)
    img, st = _render(small, "hair-neural", 4, seed=5, beta=100)
    assert np.array_equal(img, ref) and st["reduces_to"].startswith("hair-pt")


def test04_trace_fn_paths_are_hair_pts_paths(small):
    """The trace_fn contract: all-pixel records at beta >= depth are hair-pt's L for that
    sample, bit for bit (count samples in one launch too); pixel records split the same path
    into L' + E (hair-pt's at beta 1)."""
    from usd_scenes.device import upload
    from warp_hair.hair_device import upload_hair
    from warp_hair.neural_trace import HairTracer

    w, h = RES
    L, _ = _render(small, "hair-pt", 1, seed=2, beta=100)
    _, st1 = _render(small, "hair-pt", 1, seed=2, beta=1)
    dscene = upload(small, "cpu")
    tracer = HairTracer(dscene, upload_hair(small, "cpu"), small.camera, w, h, spp=1, max_depth=100, rr_start=8)
    tb = tracer(100, None, 2, 0)
    assert np.array_equal(tb.radiance.numpy().reshape(h, w, 3), L) and tb.residual is None
    pix = np.array([0, 37, 130, 255], np.int32)
    tr = tracer(1, wp.array(pix, dtype=wp.int32, device="cpu"), 2, 0)
    assert np.allclose(tr.residual.numpy(), st1["_E"].reshape(-1, 3)[pix], rtol=1e-6, atol=0)
    assert np.allclose(tr.radiance.numpy(), st1["_L_prime"].reshape(-1, 3)[pix], rtol=1e-6, atol=0)
    both = tracer(100, None, 2, 0, count=2).radiance.numpy()  # record j * n + p: pixel p, sample j
    one = tracer(100, None, 2, 1).radiance.numpy()
    assert np.array_equal(both[: w * h], L.reshape(-1, 3)) and np.array_equal(both[w * h:], one)
    tb = tracer(100, None, 2, 0)
    hair = tb.hair.numpy() != 0  # hit features: unit tangent and unit direction on every hair record
    assert hair.any() and np.allclose(np.linalg.norm(tb.features.tangent.numpy()[hair], axis=1), 1.0, atol=1e-5)
    assert np.allclose(np.linalg.norm(tb.features.direction.numpy()[hair], axis=1), 1.0, atol=1e-5)


def test05_nrc_baseline_runs_and_is_finite(furnace):
    """NRC: cache at the end of a beta = 1 path; in the furnace it too must land near 1."""
    img, st = _render(furnace, "hair-nrc", 16, seed=0, beta=1)
    assert np.all(np.isfinite(img)) and st["_sigma"].mean() > 0.1 and st["train_vertices"] == 4
    assert abs(img.mean() - 1.0) < 0.1 and len(st["losses"]) == 16


def test06_cli_reports_stages_losses_and_records(tmp_path, capsys):
    import json

    from usd_scenes.cli import main

    out = tmp_path / "hair.exr"
    rc = main([f"{DATA}/hair_small.usda", "-o", str(out), "--method", "hair-neural", "--beta", "1",
               "--resolution", "16", "12", "--spp", "2", "--device", "cpu", "--json", "--no-preview", "--profile"])
    s = json.loads(capsys.readouterr().out)
    assert rc == 0 and out.exists() and s["method"] == "hair-neural" and s["beta"] == 1
    assert {"compile", "warmup", "path_trace", "training", "inference"} <= set(s["stages"])
    assert set(s["stage_shares"]) >= {"path_tracing", "training", "inference"} and len(s["losses"]) == 2
    assert s["nonfinite_targets"] >= 0 and s["train_records"] >= 1


def test07_auto_runs_hair_neural_only_where_a_probe_finds_most_rays_beyond_beta(small, monkeypatch):
    """`--method auto` on curves: a 1-spp hair-pt probe measures the share of rays beyond beta
    and picks hair-neural only at or above AUTO_NEURAL_SHARE; the image is that method's own."""
    from warp_hair import methods

    assert methods.rays_beyond([1, 0, 2], 1) == pytest.approx(2 / 7)  # 1 + 3 rays; 1 of them beyond depth 1
    assert methods.rays_beyond([0, 4], 1) == 0.0
    img, st = _render(small, "auto", 2, seed=6, beta=5)
    ref, _ = _render(small, "hair-pt", 2, seed=6, beta=5)
    assert st["method"] == "hair-pt" and st["auto"]["rays_beyond_beta"] < methods.AUTO_NEURAL_SHARE
    assert np.array_equal(img, ref) and "auto_probe" in st["stages"]
    monkeypatch.setattr(methods, "AUTO_NEURAL_SHARE", 0.0)
    img, st = _render(small, "auto", 2, seed=6, beta=1)
    ref, _ = _render(small, "hair-neural", 2, seed=6, beta=1)
    assert st["method"] == "hair-neural" and st["auto"]["chose"] == "hair-neural" and np.array_equal(img, ref)


def test08_sigma_output_follows_beta_and_is_reported(small):
    """softplus up to beta 2, linear beyond (warp_hair.methods.default_sigma_output); an explicit
    choice wins; the stats name the one used."""
    _, st1 = _render(small, "hair-neural", 1, seed=1, beta=1)
    _, st5 = _render(small, "hair-neural", 1, seed=1, beta=5)
    _, stx = _render(small, "hair-neural", 1, seed=1, beta=5, sigma_output="softplus")
    assert (st1["sigma_output"], st5["sigma_output"], stx["sigma_output"]) == ("softplus", "linear", "softplus")
    assert "stage_shares" in st1  # profiling is on by default on the CPU (off on CUDA)
    from warp_hair.methods import default_sigma_output

    assert [default_sigma_output(b) for b in (1, 2, 3, 13)] == ["softplus", "softplus", "linear", "linear"]


@pytest.mark.parametrize("method", ["hair-neural", "hair-nrc"])
def test09_training_paths_ahead_change_nothing(small, method):
    """online.TrainAhead issues the training paths train_ahead iterations before their step,
    into rotating buffer slots: the records, the steps and so the image must be bit for bit
    those of ahead 0. spp 7 at 3 per iteration: iterations of 3, 3 and 1 samples, so slots are
    reused and the last one is resized."""
    kw = {"samples_per_iteration": 3, "beta": 1}
    a, sa = _render(small, method, 7, seed=2, train_ahead=0, **kw)
    b, sb = _render(small, method, 7, seed=2, train_ahead=2, **kw)
    assert (sa["train_ahead"], sb["train_ahead"]) == (0, 2)
    assert np.array_equal(a, b) and sa["losses"] == sb["losses"] and len(sa["losses"]) == 3
    with pytest.raises(ValueError, match="train_ahead"):
        _render(small, method, 1, train_ahead=-1)
