"""warp_ltc.occupancy: register caps from CAPS and the WARP_PBR_MAX_REGISTERS override, module
options from WARP_PBR_KERNEL_OPTIONS."""

import pytest
import warp as wp

from warp_ltc import occupancy, reference


def test_caps_and_environment_override(monkeypatch):
    monkeypatch.delenv(occupancy.ENV, raising=False)
    assert occupancy.register_cap("pt") == occupancy.CAPS["pt"]
    monkeypatch.setenv(occupancy.ENV, "ltc=80, pt=0")
    assert occupancy.register_cap("pt") is None and occupancy.register_cap("ltc") == 80
    assert occupancy.kernel_options("ltc") == {"cuda_max_registers": 80} and occupancy.kernel_options("pt") == {}
    monkeypatch.setenv(occupancy.ENV, "pt=many")
    with pytest.raises(ValueError, match="pt=many"):
        occupancy.register_cap("pt")
    monkeypatch.delenv(occupancy.ENV)
    with pytest.raises(KeyError, match="no register cap"):
        occupancy.register_cap("nonsense")


def test_module_options_override(monkeypatch):
    monkeypatch.delenv(occupancy.ENV, raising=False)
    monkeypatch.delenv(occupancy.OPTIONS_ENV, raising=False)
    assert occupancy.module_options("hair_pt") == occupancy.OPTIONS["hair_pt"]
    monkeypatch.setenv(occupancy.OPTIONS_ENV, "hair_pt:max_unroll=1;hair_pt:fast_math=0;pt:fast_math=0")
    assert occupancy.module_options("hair_pt") == {**occupancy.OPTIONS["hair_pt"], "max_unroll": 1, "fast_math": False}
    assert occupancy.kernel_options("pt") == {"cuda_max_registers": occupancy.CAPS["pt"],
                                              "module_options": {"fast_math": False}}
    assert occupancy.module_options("ltc") == {}
    a = reference.pt_kernel()
    assert a.module.options["fast_math"] is False
    monkeypatch.setenv(occupancy.OPTIONS_ENV, "pt:fast_math=1")
    b = reference.pt_kernel()
    assert b is not a and b.module.options["fast_math"] is True
    monkeypatch.setenv(occupancy.OPTIONS_ENV, "pt:unroll=1")
    with pytest.raises(ValueError, match="pt:unroll=1"):
        occupancy.module_options("pt")


def test_ltc_kernels_take_module_options_and_the_ratio_switch(monkeypatch):
    """The LTC shading kernels are cached by their options (a dict among them) and by ltc_ratio."""
    from warp_ltc.camera_kernel import VIS_NONE, shading_kernel

    monkeypatch.delenv(occupancy.ENV, raising=False)
    monkeypatch.setenv(occupancy.OPTIONS_ENV, "ltc:fast_math=1")
    a = shading_kernel(False, VIS_NONE)
    assert a.module.options["fast_math"] is True and shading_kernel(False, VIS_NONE) is a
    assert shading_kernel(False, VIS_NONE, ratio=False) is not a
    monkeypatch.delenv(occupancy.OPTIONS_ENV)
    b = shading_kernel(False, VIS_NONE)
    assert b is not a and not b.module.options.get("fast_math", False)


def test_one_kernel_per_cap(monkeypatch):
    monkeypatch.delenv(occupancy.ENV, raising=False)
    monkeypatch.setitem(occupancy.CAPS, "pt", 64)
    a, b = reference.pt_kernel(), reference.pt_kernel()
    monkeypatch.setitem(occupancy.CAPS, "pt", 128)
    c = reference.pt_kernel()
    assert a is b and c is not a and c.module is not a.module


def _matrices(x: wp.array[wp.mat44], y: wp.array[wp.mat44]):
    i = wp.tid()
    m = x[i]
    y[i] = m * m * wp.inverse(m) * m


def _resources(kernel, folder):
    from benchmarks.gpu.kernel_resources import kernel_resources

    paths = wp.compile_aot_module(kernel.module, arch=90, module_dir=folder, use_ptx=False)
    res = [r for p in paths if str(p).endswith(".cubin") for r in kernel_resources(str(p)).values()]
    assert len(res) == 1
    return res[0]


def test_kernel_resources_reads_a_cap_from_a_cubin(tmp_path):
    """benchmarks.gpu.kernel_resources on CUBINs that NVRTC builds here (no GPU needed): a
    kernel that wants more than 32 registers, uncapped and capped at 32 (which spills)."""
    free = _resources(wp.kernel(_matrices, module="unique", enable_backward=False), tmp_path / "free")
    capped = _resources(wp.kernel(_matrices, module="unique", enable_backward=False, cuda_max_registers=32),
                        tmp_path / "capped")
    assert free["registers"] > 32 and free["stack_bytes"] == 0
    assert capped["registers"] <= 32 and capped["stack_bytes"] > 0 and capped["sass_bytes"] > 0
