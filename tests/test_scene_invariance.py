"""Scale and offset invariance of the reference PT (a small version of benchmarks.stress)."""

import numpy as np
import pytest

import usd_scenes
from usd_scenes.render import RenderOptions, render_with_stats
from usd_scenes.scene import transformed


@pytest.fixture(scope="module")
def base():
    scene = usd_scenes.load(usd_scenes.default_scene_path())
    return scene, render(scene)


def render(scene):
    img, stats = render_with_stats(scene, "pt", RenderOptions(spp=16, max_depth=2, device="cpu", resolution=(32, 18), seed=3))
    assert stats["rejected_samples"] == 0 and np.isfinite(img).all()
    return img.astype(np.float64)


@pytest.mark.parametrize("scale,offset", [(1e-3, 0.0), (1e3, 0.0), (1.0, 1e4)])
def test_scaled_or_translated_scene_renders_the_same_image(base, scale, offset):
    scene, ref = base
    img = render(transformed(scene, scale, (offset, offset, offset)))
    # The same seed draws the same samples, so only float32 geometry rounding differs:
    # a few edge samples may change hits, the image as a whole may not.
    rel = abs(img.mean() - ref.mean()) / ref.mean()
    assert rel < 5e-3, f"mean changed by {rel:.2e}"
    close = np.isclose(img, ref, rtol=0.05, atol=0.01 * ref.max())
    assert close.mean() > 0.97, f"only {close.mean():.3f} of pixel values agree"
