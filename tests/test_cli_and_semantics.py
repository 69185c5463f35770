"""UsdLux radiance semantics as seen in images, and the warp-render CLI."""

import json
import shutil

import numpy as np
import pytest
from pxr import Usd, UsdLux

import usd_scenes
from usd_scenes.cli import main
from usd_scenes.film import read_exr
from usd_scenes.render import RenderOptions, render_with_stats

RECT = usd_scenes.default_scene_path().replace("default.usda", "lambert_rect.usda")
BOX = RECT.replace("lambert_rect", "shadow_box")  # box edges: pixels for the analytic methods to refine


def render_variant(tmp_path, name, **inputs):
    path = tmp_path / f"{name}.usda"
    shutil.copy(RECT, path)
    stage = Usd.Stage.Open(str(path))
    light = UsdLux.RectLight(stage.GetPrimAtPath("/World/Light"))
    for k, v in inputs.items():
        getattr(light, f"Get{k}Attr")().Set(v)
    stage.Save()
    img, _ = render_with_stats(str(path), "pt", RenderOptions(spp=4, max_depth=1, device="cpu", resolution=(8, 8)))
    return img


@pytest.mark.parametrize("inputs,factor", [
    ({"Intensity": 20.0}, (2.0, 2.0, 2.0)),
    ({"Exposure": 1.0}, (2.0, 2.0, 2.0)),
    ({"Exposure": -2.0}, (0.25, 0.25, 0.25)),
    ({"Color": (1.0, 0.5, 0.25)}, (1.0, 0.5, 0.25)),
    ({"Normalize": True}, (0.25, 0.25, 0.25)),  # divided by the 2 x 2 light's area
])
def test_rect_light_inputs_scale_the_image_exactly(tmp_path, inputs, factor):
    base = render_variant(tmp_path, "base")
    img = render_variant(tmp_path, "variant", **inputs)
    assert base.max() > 0
    np.testing.assert_array_equal(img, base * np.array(factor, np.float32))


def test_no_argument_renders_default_scene(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["--spp", "1", "--resolution", "32", "18", "--no-progress"]) == 0
    img = read_exr(tmp_path / "render.exr")
    assert img.shape == (18, 32, 3) and np.isfinite(img).all() and img.max() > 0
    assert (tmp_path / "render.png").stat().st_size > 0


def test_json_reports_method_and_stages(tmp_path, capsys):
    out = tmp_path / "x.exr"
    assert main([RECT, "-o", str(out), "--method", "pt", "--spp", "1", "--resolution", "8", "8", "--json", "--no-preview"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["method"] == "pt" and "path_trace" in info["stages"] and "hair" in info["skipped"]
    assert not (tmp_path / "x.png").exists()


@pytest.mark.parametrize("argv,k,refine,neighbours,msaa", [
    ([], 1, 16, True, True),  # the default: one ray, neighbour edges multisampled 16 x 16
    (["--spp", "4"], 2, 4, False, False),  # --spp given: a 2 x 2 grid, edges refined x4
    (["--edge-refine", "8"], 1, 8, True, True),  # a flag given wins over the default's
])
def test_analytic_methods_default_to_one_ray_with_multisampled_edges(tmp_path, capsys, argv, k, refine, neighbours, msaa):
    from warp_ltc.camera_launch import refined_rays

    assert main([BOX, "-o", str(tmp_path / "a.exr"), "--method", "ltc-shadow", "--resolution", "48", "32", "--json",
                 "--no-preview", *argv]) == 0
    info = json.loads(capsys.readouterr().out)
    assert (info["edge_refine"], info["edge_neighbours"], info["edge_msaa"] > 0) == (refine, neighbours, msaa)
    assert info["edge_pixels"] > 0 and info["camera_rays"] == refined_rays(48, 32, k, refine, info["edge_pixels"], neighbours)


@pytest.mark.parametrize("method", ["ltc", "ltc-shadow"])
def test_ltc_ratio_is_on_by_default_and_off_with_its_flag(tmp_path, capsys, method):
    """default.usda has GGX receivers, so the correction changes the image; --json says which ran.
    A value that is neither on nor off is a clear error."""
    scene = usd_scenes.default_scene_path()
    imgs = {}
    for flag in ([], ["--no-ltc-ratio"]):
        out = tmp_path / f"r{len(flag)}.exr"
        assert main([scene, "-o", str(out), "--method", method, "--resolution", "32", "18", "--json", "--no-preview",
                     *flag]) == 0
        assert json.loads(capsys.readouterr().out)["ltc_ratio"] is (not flag)
        imgs[bool(flag)] = read_exr(out)
    assert np.isfinite(imgs[False]).all() and not np.array_equal(imgs[False], imgs[True])
    with pytest.raises(ValueError, match="ltc_ratio: 'maybe'"):
        render_with_stats(scene, method, RenderOptions(device="cpu", resolution=(8, 8), max_depth=1,
                                                       extra={"ltc_ratio": "maybe"}))


def test_python_api_takes_the_same_method_defaults():
    opts = RenderOptions(device="cpu", resolution=(24, 16))
    _, st = render_with_stats(BOX, "ltc-shadow", opts)
    assert (st["edge_neighbours"], st["edge_refine"], st["edge_msaa"] > 0) == (True, 16, True)
    assert opts.spp is None and opts.extra == {}  # the caller's options are not changed
    _, st = render_with_stats(RECT, "pt", RenderOptions(device="cpu", resolution=(8, 8), max_depth=1))
    assert st["spp"] == 16


@pytest.mark.parametrize("argv,needle", [
    (["/nonexistent/scene.usda"], "/nonexistent/scene.usda"),
    ([RECT, "--method", "future"], "not available yet"),
    ([RECT, "--method", "bogus"], "unknown method"),
])
def test_bad_input_exits_nonzero_with_one_line_error(argv, needle, capsys, tmp_path, monkeypatch):
    from usd_scenes.render import METHODS, Method, _load_methods

    _load_methods()  # a declared but unimplemented method, as issues land one by one
    monkeypatch.setitem(METHODS, "future", Method("future", None, "a method to come", "not available yet (planned)"))
    assert main(argv + ["-o", str(tmp_path / "o.exr"), "--spp", "1"]) != 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0]


def test_json_stdout_is_pure_json_in_a_fresh_process(tmp_path):
    """Warp prints a banner when it starts; --json must keep stdout parseable anyway."""
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-m", "usd_scenes.cli", RECT, "-o", str(tmp_path / "j.exr"), "--method", "pt",
                          "--spp", "1", "--resolution", "8", "8", "--json"], capture_output=True, text=True, check=True)
    assert json.loads(out.stdout)["method"] == "pt"


def test_auto_picks_what_computes_the_request():
    from usd_scenes.render import RenderOptions, resolve_method

    data = usd_scenes.default_scene_path().replace("default.usda", "")
    rect, dome = usd_scenes.load(RECT), usd_scenes.load(data + "dome.usda")
    assert resolve_method("auto", rect, RenderOptions(max_depth=1)).name == "ltc-shadow"
    assert resolve_method("auto", rect, RenderOptions(max_depth=8)).name == "pt"  # indirect light asked for
    assert resolve_method("auto", dome, RenderOptions(max_depth=1)).name == "pt"  # LTC cannot light a dome
