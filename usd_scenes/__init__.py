"""USD scenes in, images out: loading, device upload, film and the `warp-render` CLI."""

from .scene import Camera, Curves, Light, LightKind, Material, MaterialKind, Mesh, Scene


def default_scene_path() -> str:
    from importlib.resources import files

    return str(files("usd_scenes") / "data" / "default.usda")


def load(path: str) -> Scene:
    """Read a USD stage (usda, usdc, usdz) into a host-side Scene; see usd_scenes.loader."""
    from .loader import load_stage

    return load_stage(path)


def render(scene, method: str = "auto", spp: int = 16, device: str | None = None, **kwargs):
    """Render a Scene (or a path) to a (H, W, 3) float32 numpy image; see usd_scenes.render."""
    from .render import render as _render

    return _render(scene, method=method, spp=spp, device=device, **kwargs)


__all__ = [
    "Camera", "Curves", "Light", "LightKind", "Material", "MaterialKind", "Mesh", "Scene",
    "default_scene_path", "load", "render",
]
