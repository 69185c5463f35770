"""Neural hair radiance (issue 8): encoding, MLP learning, interop, trainer robustness, driver.
One property per test; CPU, small batches, one torch thread."""

from __future__ import annotations

import math

import numpy as np
import pytest
import warp as wp

torch = pytest.importorskip("torch", reason="hair-neural needs torch; install it to run these tests")
torch.set_num_threads(1)

from warp_hair.encoding import HashGrid, one_blob, vertex_index  # noqa: E402
from warp_hair.hashgrid import GridLayout  # noqa: E402
from warp_hair.neural import HitFeatures, OnlineTrainer, TraceBatch, render_hair_neural, training_count  # noqa: E402
from warp_hair.mlp import relative_l2  # noqa: E402

BOUNDS = ((-2.0, 0.0, -1.0), (2.0, 3.0, 1.0))
CUDA = wp.is_cuda_available()


def unit(n: int, gen: torch.Generator) -> torch.Tensor:
    v = torch.randn(n, 3, generator=gen)
    return v / v.norm(dim=1, keepdim=True)


def synthetic_records(n: int, seed: int) -> tuple[torch.Tensor, ...]:
    """A smooth, positive E field over (x, omega, t) with per-channel structure."""
    gen = torch.Generator().manual_seed(seed)
    lo, hi = (torch.tensor(b) for b in BOUNDS)
    p = lo + torch.rand(n, 3, generator=gen) * (hi - lo)
    w, t = unit(n, gen), unit(n, gen)
    u = (p - lo) / (hi - lo)
    base = 0.5 + 0.3 * torch.sin(2 * math.pi * u[:, 0]) * torch.cos(math.pi * u[:, 1]) + 0.15 * w[:, 2] * t[:, 0]
    e = base.unsqueeze(1) * torch.tensor([1.0, 0.7, 0.4]) + 0.1 * u[:, 2:3]
    return p, w, t, e


def as_warp(*ts: torch.Tensor):
    return [wp.from_torch(x.contiguous(), dtype=wp.vec3) for x in ts]


def features(p, w, t) -> HitFeatures:
    return HitFeatures(*as_warp(p, w, t))


def test_01_one_blob_partition_of_unity_continuous_linear():
    v = torch.linspace(0.0, 1.0, 10001).unsqueeze(1)
    enc = one_blob(v, 4)
    assert torch.allclose(enc.sum(1), torch.ones(10001), atol=1e-6)
    assert float((enc[1:] - enc[:-1]).abs().max()) <= 3 * 1e-4 + 1e-6  # Lipschitz (bins - 1)
    nodes = torch.arange(4.0) / 3.0
    assert torch.allclose(enc @ nodes, v[:, 0], atol=1e-6)  # reproduces v: no value favoured


def test_02_directions_remapped_before_one_blob():
    tr = OnlineTrainer(BOUNDS, seed=0)
    w = torch.tensor([[-1.0, 0.0, 1.0]] * 2)
    p = torch.tensor([BOUNDS[0], BOUNDS[1]])
    pos01, dirs01, finite = tr.encode_inputs(features(p, w, w))
    assert torch.equal(pos01, torch.tensor([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]])) and bool(finite.all())
    enc = one_blob(dirs01[:1, :3], 4).view(3, 4)
    assert torch.allclose(enc, torch.tensor([[1.0, 0, 0, 0], [0, 0.5, 0.5, 0], [0, 0, 0, 1.0]]))


def test_03_dense_level_is_collision_free():
    lay = GridLayout()
    res, dense = lay.resolutions(), lay.dense()
    assert dense[0] == 1 and (res[0] + 1) ** 3 <= lay.table_size and dense[1:].sum() == 0
    v = int(res[0]) + 1
    ijk = torch.stack(torch.meshgrid(*(torch.arange(v),) * 3, indexing="ij"), -1).reshape(-1, 1, 3)
    rows = vertex_index(ijk, torch.tensor([[res[0]]]), torch.tensor([[1]]), lay.table_size)
    assert rows.unique().numel() == v**3 and int(rows.max()) < lay.table_size


@pytest.mark.parametrize("backend", ["torch", "warp"])
def test_04_dense_level_interpolates_linear_exactly(backend):
    grid = HashGrid(backend=backend, generator=torch.Generator().manual_seed(0))
    n_res = int(grid.res[0])
    v = n_res + 1
    ijk = torch.stack(torch.meshgrid(*(torch.arange(v),) * 3, indexing="ij"), -1).reshape(-1, 3)
    rows = ijk[:, 0] + v * (ijk[:, 1] + v * ijk[:, 2])
    a = torch.tensor([[0.7, -1.3, 0.4], [0.2, 0.5, -0.9]])  # two features, two linear functions
    b = torch.tensor([0.1, -0.3])
    with torch.no_grad():
        grid.table[0, rows] = (ijk.float() / n_res) @ a.T + b
    x = torch.rand(4096, 3, generator=torch.Generator().manual_seed(1))
    got = grid(x)[:, :2]
    assert float((got - (x @ a.T + b)).detach().abs().max()) < 2e-6


def test_05_warp_backend_matches_torch_forward_and_backward():
    gen = lambda: torch.Generator().manual_seed(5)  # noqa: E731
    g_t, g_w = HashGrid(backend="torch", generator=gen()), HashGrid(backend="warp", generator=gen())
    with torch.no_grad():
        g_t.table.normal_(generator=torch.Generator().manual_seed(2))
        g_w.table.copy_(g_t.table)
    x = torch.rand(2048, 3, generator=torch.Generator().manual_seed(3))
    upstream = torch.randn(2048, 32, generator=torch.Generator().manual_seed(4))
    y_t, y_w = g_t(x), g_w(x)
    (y_t * upstream).sum().backward()
    (y_w * upstream).sum().backward()
    assert float((y_t - y_w).detach().abs().max()) < 1e-5
    assert float((g_t.table.grad - g_w.table.grad).abs().max()) < 1e-4 * float(g_t.table.grad.abs().max())


def _check_shared(device: str) -> None:
    a = wp.zeros(64, dtype=wp.vec3, device=device)
    t = wp.to_torch(a)
    assert t.data_ptr() == a.ptr and t.shape == (64, 3)
    t[3, 1] = 7.0  # a write through torch is seen by Warp: same memory
    assert a.numpy()[3, 1] == 7.0
    u = torch.zeros(32, 3, device=t.device)
    b = wp.from_torch(u, dtype=wp.vec3)
    assert b.ptr == u.data_ptr() and b.shape == (32,)


def test_06_interop_is_zero_copy_cpu():
    _check_shared("cpu")
    p, w, tng, e = synthetic_records(16, 0)
    f = features(p, w, tng)
    from warp_hair.trainer import vec3_view
    assert vec3_view(f.position).data_ptr() == f.position.ptr


@pytest.mark.cuda
@pytest.mark.skipif(not CUDA, reason="needs a CUDA device")
def test_07_interop_is_zero_copy_cuda():
    _check_shared("cuda:0")


def test_08_learns_smooth_field_tenfold_within_60_steps():
    """Bound: 60 Adam steps of 2048 records; the held-out loss must fall at least 10x
    (measured: 0.270 -> 0.0071 after 50 steps, 38x)."""
    tr = OnlineTrainer(BOUNDS, seed=0, batch=2048)
    p, w, t, e = synthetic_records(4096, seed=99)  # held out
    held = features(p, w, t)

    def held_loss() -> float:
        out = wp.empty(len(held), dtype=wp.vec3)
        tr.infer(held, out)
        return float(relative_l2(wp.to_torch(out), e))

    before = held_loss()
    for k in range(60):
        p_k, w_k, t_k, e_k = synthetic_records(2048, seed=k)
        tr.step(features(p_k, w_k, t_k), as_warp(e_k)[0])
    after = held_loss()
    assert after < before / 10, (before, after)


def test_09_nonfinite_targets_dropped_and_counted():
    p, w, t, e = synthetic_records(512, seed=1)
    bad = torch.arange(0, 512, 13)  # 40 records
    e_bad = e.clone()
    e_bad[bad[::2], 0] = float("nan")
    e_bad[bad[1::2], 2] = float("inf")
    mask = torch.ones(512, dtype=torch.int32)
    mask[1] = 0  # masked (not hair): skipped but not counted
    good = torch.tensor([i for i in range(512) if i not in set(bad.tolist()) | {1}])
    a, b = OnlineTrainer(BOUNDS, seed=4), OnlineTrainer(BOUNDS, seed=4)
    loss_a = a.step(features(p, w, t), as_warp(e_bad)[0], wp.from_torch(mask))
    loss_b = b.step(features(p[good], w[good], t[good]), as_warp(e[good])[0])
    assert a.nonfinite == len(bad) and b.nonfinite == 0
    assert torch.isfinite(loss_a) and abs(float(loss_a) - float(loss_b)) <= 1e-5 * float(loss_b)
    assert all(bool(torch.isfinite(q).all()) for q in a.model.parameters())


def test_10_deterministic_with_fixed_seed_cpu():
    def run() -> tuple[list, torch.Tensor]:
        tr = OnlineTrainer(BOUNDS, seed=11, batch=1024)
        for k in range(8):
            p, w, t, e = synthetic_records(1024, seed=k)
            tr.step(features(p, w, t), as_warp(e)[0])
        p, w, t, _ = synthetic_records(256, seed=50)
        out = wp.empty(256, dtype=wp.vec3)
        tr.infer(features(p, w, t), out)
        return [q.detach().clone() for q in tr.model.parameters()], wp.to_torch(out).clone()

    (pa, oa), (pb, ob) = run(), run()
    assert all(torch.equal(x, y) for x, y in zip(pa, pb)) and torch.equal(oa, ob)
    pc = [q.detach() for q in OnlineTrainer(BOUNDS, seed=12).model.parameters()]
    assert not torch.equal(pa[-2], pc[-2])  # the seed matters


# ------------------------------------------------------------------------- driver, fake tracer

LP_TRUNC = 0.2  # L' of every beta-truncated path
LP_FULL_MARK = 1000.0  # L' of full (training) paths: must never reach the image
E_MEAN = (0.3, 0.2, 0.1)


@wp.kernel
def fake_trace_kernel(width: int, height: int, full: int, seed: int, sample: int, pixels: wp.array[wp.int32],
                      lp: wp.array[wp.vec3], e: wp.array[wp.vec3], pos: wp.array[wp.vec3], wo: wp.array[wp.vec3],
                      tan: wp.array[wp.vec3], hair: wp.array[wp.int32]):
    i = wp.tid()
    n = width * height
    pix = wp.where(full != 0, pixels[i], i % n)
    sample += wp.where(full != 0, 0, i // n)  # record j * n + p: pixel p's sample `sample + j`
    u = (float(pix % width) + 0.5) / float(width)
    v = (float(pix // width) + 0.5) / float(height)
    pos[i] = wp.vec3(-2.0 + 4.0 * u, 3.0 * v, 0.0)
    wo[i] = wp.normalize(wp.vec3(u - 0.5, v - 0.5, 1.0))
    tan[i] = wp.normalize(wp.vec3(1.0, 0.3 * v, 0.2))
    hair[i] = wp.where((u - 0.5) * (u - 0.5) + (v - 0.5) * (v - 0.5) < 0.16, 1, 0)
    rng = wp.rand_init(seed, pix * 64 + sample)
    noise = 1.0 + 0.5 * (wp.randf(rng) - 0.5)  # E samples are noisy around E_MEAN
    lp[i] = wp.where(full != 0, wp.vec3(LP_FULL_MARK), wp.vec3(LP_TRUNC))
    e[i] = wp.vec3(0.3, 0.2, 0.1) * noise


class FakeTracer:
    def __init__(self, width: int, height: int):
        self.width, self.height = width, height
        self.calls: list[tuple[int | None, int]] = []

    def __call__(self, beta, pixels, seed, sample, count=1, slot=0) -> TraceBatch:
        n = self.width * self.height * count if pixels is None else pixels.shape[0]
        arr = [wp.empty(n, dtype=wp.vec3) for _ in range(5)]
        hair = wp.empty(n, dtype=wp.int32)
        dummy = wp.empty(1, dtype=wp.int32)
        wp.launch(fake_trace_kernel, dim=n, inputs=[self.width, self.height, int(pixels is not None), seed, sample,
                                                    pixels if pixels is not None else dummy], outputs=[*arr, hair])
        self.calls.append((None if pixels is None else n, seed))
        return TraceBatch(arr[0], HitFeatures(arr[2], arr[3], arr[4]), hair, arr[1] if pixels is not None else None)


@pytest.mark.parametrize("k,ahead", [(1, 0), (1, 2), (3, 2)])
def test_11_driver_adds_sigma_once_and_only_on_hair(k, ahead):
    """k samples per iteration (3: iterations of 3 and 1 samples): still L' + sigma per sample,
    with the training paths issued `ahead` iterations before their step."""
    w, h, spp = 32, 32, 4
    fake = FakeTracer(w, h)
    tr = OnlineTrainer(BOUNDS, seed=0, batch=2048)
    all_px = wp.array(np.arange(w * h, dtype=np.int32))
    for step in range(150):  # fresh noisy E at every pixel each step (non-hair ones are masked)
        warm = fake(5, all_px, 123, step)
        tr.step(warm.features, warm.residual, warm.hair)
    fake.calls.clear()
    probe = FakeTracer(w, h)(5, None, 0, 0)  # the same per-pixel features the driver sees
    seen: list[np.ndarray] = []
    expect = np.zeros((w * h, 3))

    counts = [min(k, spp - s0) for s0 in range(0, spp, k)]  # samples per iteration

    def after_iteration(i, train_batch, px):
        # The network does not change between the driver's inference and this call, so this
        # recomputes exactly what every pixel should have received: L' + sigma, nothing else.
        seen.append(px.numpy().copy())
        sig = wp.empty(w * h, dtype=wp.vec3)
        tr.infer(probe.features, sig, probe.hair)
        expect[:] += counts[i] * (LP_TRUNC + sig.numpy())

    img, stats = render_hair_neural(fake, tr, w, h, spp=spp, beta=5, seed=7, on_iteration=after_iteration,
                                    samples_per_iteration=k, train_ahead=ahead)
    hair = probe.hair.numpy().reshape(h, w) != 0
    ms = [training_count(w * h, tr.batch, 0.016 * c) for c in counts]  # k times the records for k samples
    assert stats["iterations"] == len(counts) and stats["train_records_total"] == sum(ms)
    assert stats["train_records"] == training_count(w * h, tr.batch) and (k == 1 or ms[0] > ms[-1])
    assert [len(np.unique(s)) for s in seen] == ms
    assert not np.array_equal(seen[0], seen[1])  # chosen anew each iteration
    assert np.all(img[~hair] == np.float32(LP_TRUNC))  # no sigma, no full-path L' off hair
    # Training pixels included: exactly L' + sigma (an extra E sample would add >= 0.025).
    assert float(np.abs(img - (expect / spp).reshape(h, w, 3)).max()) < 1e-6
    # And sigma has learned E: within 0.03 of L' + E_MEAN on hair (measured max 0.017).
    assert float(np.abs(img[hair] - (LP_TRUNC + np.array(E_MEAN))).max()) < 0.03
    order = ms[:ahead] + [x for i in range(len(ms)) for x in ms[i + ahead:i + ahead + 1] + [None]]
    assert [c[0] for c in fake.calls] == order and stats["nonfinite_targets"] == 0


def sparse_records(n: int, seed: int, p_hit: float = 0.02, scale: float = 0.01) -> tuple[torch.Tensor, ...]:
    """E as beta >= 5 on dense hair sees it: small on average, 0 in most records, heavy-tailed in
    the rest (lognormal, mean 1); returns the records and their mean field."""
    p, w, t, e = synthetic_records(n, seed)
    g = torch.Generator().manual_seed(10_000 + seed)
    hit = (torch.rand(n, 1, generator=g) < p_hit).to(e.dtype)
    tail = torch.exp(torch.randn(n, 1, generator=g) * 1.5 - 1.125)
    return p, w, t, scale * e * hit * tail / p_hit, scale * e


def test_12_linear_output_keeps_sparse_e_that_softplus_loses():
    """The softplus output collapses on such targets (measured: mean prediction 1e-18 of the
    mean field after 100 steps, seeds 0 and 1); output="linear" must keep it (measured 0.89 /
    0.61) and never infer a negative value."""
    tr = OnlineTrainer(BOUNDS, seed=0, batch=2048, output="linear")
    hp, hw, ht, _, field = sparse_records(4096, seed=999)
    for k in range(100):
        p, w, t, e, _ = sparse_records(2048, seed=k)
        tr.step(features(p, w, t), as_warp(e)[0])
    out = wp.empty(4096, dtype=wp.vec3)
    tr.infer(features(hp, hw, ht), out)
    sigma = wp.to_torch(out)
    assert float(sigma.min()) >= 0.0
    ratio = float(sigma.mean() / field.mean())
    assert 0.5 < ratio < 1.5, ratio
    with pytest.raises(ValueError, match="sigma output 'exp'"):
        OnlineTrainer(BOUNDS, output="exp")


def _stream_flags(stream: wp.Stream) -> int:
    import ctypes

    flags = ctypes.c_uint(0)
    libcuda = ctypes.CDLL("libcuda.so.1")
    assert libcuda.cuStreamGetFlags(ctypes.c_void_p(stream.cuda_stream), ctypes.byref(flags)) == 0
    return flags.value


@pytest.mark.cuda
@pytest.mark.skipif(not CUDA, reason="needs a CUDA device")
def test_13_loop_streams_are_non_blocking_cuda():
    """The online loop's overlap rests on this (warp_hair.online.loop_stream): its main stream and
    the training paths' streams must be non-blocking (CU_STREAM_NON_BLOCKING = 1), or the legacy
    default stream serialises them; and the loop must not run on the legacy stream (handle 0)."""
    from warp_hair.online import loop_side_stream, loop_stream

    dev = wp.get_device("cuda:0")
    assert _stream_flags(loop_side_stream(dev)) & 1
    with loop_stream(dev):
        main = wp.get_stream(dev)
        assert main.cuda_stream != 0 and _stream_flags(main) & 1
        assert wp.stream_from_torch(torch.cuda.current_stream()).cuda_stream == main.cuda_stream

