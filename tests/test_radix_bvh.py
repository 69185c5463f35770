"""warp_hair.radix_bvh and ploc_bvh: the tree holds every item once, each stored child box
contains its subtree, no path is deeper than MAX_DEPTH (also for coincident boxes), and 0 or 1
items work (tree quality is measured in benchmarks.hair_pt, not here). The kernel PLOC build
equals the numpy one (tests/ploc_reference.py) array for array."""

import numpy as np
import pytest

from ploc_reference import build_ploc_tree_numpy
from warp_hair.ploc_bvh import build_ploc_tree
from warp_hair.radix_bvh import EMPTY, MAX_DEPTH, build_radix_tree

BUILDERS = {"radix": build_radix_tree, "ploc": build_ploc_tree}


def walk(tree):
    """(leaf items in visit order, depth of each leaf, every (box, item) containment pair)."""
    items, depths, pairs = [], [], []
    stack = [(tree.root, 0, [])]
    while stack:
        node, d, boxes = stack.pop()
        if node < 0:
            items.append(tree.order[-node - 1])
            depths.append(d)
            pairs += [(b, tree.order[-node - 1]) for b in boxes]
            continue
        for side in (0, 1):
            stack.append((tree.child[node, side], d + 1, boxes + [2 * node + side]))
    return np.array(items), np.array(depths), pairs


@pytest.mark.parametrize("builder", BUILDERS)
@pytest.mark.parametrize("kind", ["random", "coincident", "line"])
def test01_every_item_once_boxes_contain_subtrees_depth_bounded(kind, builder):
    rng = np.random.default_rng(1)
    n = 3000
    if kind == "random":
        lo = rng.uniform(-5, 5, (n, 3))
    elif kind == "coincident":
        lo = np.zeros((n, 3)) + 0.25  # one Morton code: median splits only
    else:
        lo = np.outer(np.linspace(0, 1, n) ** 8, [1.0, 2.0, 3.0])  # clustered codes
    hi = lo + (0.05 if kind == "coincident" else rng.uniform(0, 0.1, (n, 3)))
    tree = BUILDERS[builder](lo, hi)
    items, depths, pairs = walk(tree)
    assert np.array_equal(np.sort(items), np.arange(n))
    assert depths.max() <= MAX_DEPTH and tree.depth == depths.max()
    b, it = np.array([p[0] for p in pairs]), np.array([p[1] for p in pairs])
    assert np.all(tree.lo[b] <= lo[it].astype(np.float32)) and np.all(tree.hi[b] >= hi[it].astype(np.float32))
    if kind == "coincident":
        assert depths.max() <= int(np.ceil(np.log2(n))) + 1


@pytest.mark.parametrize("builder", BUILDERS)
def test02_empty_and_single_item(builder):
    empty = BUILDERS[builder](np.zeros((0, 3)), np.zeros((0, 3)))
    assert empty.root == int(EMPTY) and len(empty.child) == 0
    one = BUILDERS[builder](np.zeros((1, 3)), np.ones((1, 3)))
    assert one.root == -1 and list(one.order) == [0]
    two = BUILDERS[builder](np.zeros((2, 3)), np.ones((2, 3)))
    assert two.root == 0 and sorted(walk(two)[0]) == [0, 1]


def _boxes(kind, n, rng):
    if kind == "random":
        lo = rng.uniform(-5, 5, (n, 3))
    elif kind == "coincident":
        lo = np.zeros((n, 3)) + 0.25
    elif kind == "line":
        lo = np.outer(np.linspace(0, 1, n) ** 8, [1.0, 2.0, 3.0])
    else:  # fibre-like: thin boxes along random walks, many of them touching
        steps = rng.normal(0, 0.02, (n, 3)) + np.array([0.0, -0.01, 0.0])
        lo = np.cumsum(steps, axis=0) + np.repeat(rng.uniform(-1, 1, (n // 50 + 1, 3)), 50, axis=0)[:n]
    return lo, lo + (0.05 if kind == "coincident" else rng.uniform(0, 0.1, (n, 3)))


@pytest.mark.parametrize("kind", ["random", "coincident", "line", "fibres"])
@pytest.mark.parametrize("n", [3, 17, 4000])
def test03_kernel_ploc_is_the_numpy_ploc(kind, n):
    """Same children, the same float32 boxes bit for bit, the same leaf order and depth."""
    lo, hi = _boxes(kind, n, np.random.default_rng(n))
    a, b = build_ploc_tree(lo, hi, device="cpu"), build_ploc_tree_numpy(lo, hi)
    assert (a.root, a.depth) == (b.root, b.depth)
    for f in ("child", "lo", "hi", "order"):
        assert np.array_equal(getattr(a, f), getattr(b, f)), f


def test04_without_mutual_pairs_the_cheapest_pair_merges(monkeypatch):
    """Exact ties could leave a pass with no mutual pair (never seen in practice): the build then
    merges the cheapest pair alone. Forced here on every pass, it must still give a valid tree."""
    import warp as wp

    from warp_hair import ploc_bvh

    @wp.kernel
    def no_mutual_pairs(nn: wp.array[wp.int32], merges: wp.array[wp.int32], keeps: wp.array[wp.int32]):
        i = wp.tid()
        merges[i] = 0
        keeps[i] = 1

    monkeypatch.setattr(ploc_bvh, "mark_kernel", no_mutual_pairs)
    lo, hi = _boxes("random", 40, np.random.default_rng(4))
    tree = build_ploc_tree(lo, hi, device="cpu")
    items, depths, pairs = walk(tree)
    assert np.array_equal(np.sort(items), np.arange(40)) and tree.depth == depths.max()
    b, it = np.array([p[0] for p in pairs]), np.array([p[1] for p in pairs])
    assert np.all(tree.lo[b] <= lo[it].astype(np.float32)) and np.all(tree.hi[b] >= hi[it].astype(np.float32))


def _preorder(tree):
    """Internal node ids in pre-order (left child first), and (box lo, box hi, leaf items) per visit."""
    ids, shape, stack = [], [], [tree.root]
    while stack:
        node = stack.pop()
        if node < 0:
            shape.append(("leaf", int(tree.order[-node - 1])))
            continue
        ids.append(node)
        shape.append(("node", tree.lo[2 * node:2 * node + 2].tobytes(), tree.hi[2 * node:2 * node + 2].tobytes()))
        stack += [tree.child[node, 1], tree.child[node, 0]]
    return np.array(ids), shape


@pytest.mark.parametrize("kind", ["random", "fibres"])
def test05_depth_first_layout_renumbers_the_same_tree(kind, monkeypatch):
    """TREE_LAYOUT "depth": the breadth-first tree with its nodes renumbered in pre-order (the
    ids count 0, 1, 2, ... along a left-first walk), boxes and leaves unchanged."""
    from warp_hair import ploc_bvh

    lo, hi = _boxes(kind, 3000, np.random.default_rng(7))
    breadth = build_ploc_tree(lo, hi, device="cpu")
    monkeypatch.setattr(ploc_bvh, "TREE_LAYOUT", "depth")
    depth = build_ploc_tree(lo, hi, device="cpu")
    ids_b, shape_b = _preorder(breadth)
    ids_d, shape_d = _preorder(depth)
    assert shape_b == shape_d and (depth.root, depth.depth) == (breadth.root, breadth.depth)
    assert np.array_equal(ids_d, np.arange(len(depth.child))) and not np.array_equal(ids_b, ids_d)
