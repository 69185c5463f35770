"""warp_ltc.occupancy: register caps from CAPS and the WARP_PBR_MAX_REGISTERS override."""

import pytest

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


def test_one_kernel_per_cap(monkeypatch):
    monkeypatch.delenv(occupancy.ENV, raising=False)
    monkeypatch.setitem(occupancy.CAPS, "pt", 64)
    a, b = reference.pt_kernel(), reference.pt_kernel()
    monkeypatch.setitem(occupancy.CAPS, "pt", 128)
    c = reference.pt_kernel()
    assert a is b and c is not a and c.module is not a.module
