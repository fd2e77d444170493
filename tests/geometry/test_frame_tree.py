"""FrameTree: T between any two frames equals the composed chain."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mobigrasp.errors import FrameMismatchError, UnknownFrameError
from mobigrasp.geometry import FrameTree, RigidTransform


def _rt(rng: np.random.Generator, parent: str, child: str) -> RigidTransform:
    return RigidTransform.from_rt(
        Rotation.random(random_state=rng).as_matrix(), rng.normal(size=3), parent, child
    )


@pytest.fixture
def dora_tree() -> tuple[FrameTree, dict[str, RigidTransform]]:
    rng = np.random.default_rng(7)
    edges = {
        "camera": _rt(rng, "world", "camera"),
        "base": _rt(rng, "world", "base"),
        "shoulder": _rt(rng, "base", "shoulder"),
        "tcp": _rt(rng, "shoulder", "tcp"),
        "object": _rt(rng, "camera", "object"),
    }
    tree = FrameTree("world")
    for name in ("camera", "base", "shoulder", "tcp", "object"):
        tree.set(edges[name])
    return tree, edges


def test_query_equals_chain(dora_tree: tuple[FrameTree, dict[str, RigidTransform]]) -> None:
    tree, e = dora_tree
    T_tcp_object = tree.get("tcp", "object")
    chain = (e["base"] @ e["shoulder"] @ e["tcp"]).inverse() @ e["camera"] @ e["object"]
    assert (T_tcp_object.parent, T_tcp_object.child) == ("tcp", "object")
    np.testing.assert_allclose(T_tcp_object.matrix, chain.matrix, atol=1e-12)
    np.testing.assert_allclose(tree.get("object", "tcp").matrix, chain.inverse().matrix, atol=1e-12)
    np.testing.assert_allclose(tree.get("base", "base").matrix, np.eye(4), atol=1e-12)


def test_update_moves_subtree(dora_tree: tuple[FrameTree, dict[str, RigidTransform]]) -> None:
    tree, e = dora_tree
    before = tree.get("camera", "tcp")
    moved = RigidTransform.from_rt(np.eye(3), [1.0, 0.0, 0.0], "world", "world") @ e["base"]
    tree.set(moved.renamed("world", "base"))
    after = tree.get("camera", "tcp")
    assert not np.allclose(before.matrix, after.matrix)
    # the arm chain below the base is unchanged
    np.testing.assert_allclose(
        tree.get("base", "tcp").matrix, (e["shoulder"] @ e["tcp"]).matrix, atol=1e-12
    )


def test_errors_name_the_frames(dora_tree: tuple[FrameTree, dict[str, RigidTransform]]) -> None:
    tree, _ = dora_tree
    with pytest.raises(UnknownFrameError, match="frames in the tree: world, camera"):
        tree.get("world", "gripper")
    with pytest.raises(UnknownFrameError):
        tree.set(RigidTransform.identity("nowhere", "x"))
    with pytest.raises(FrameMismatchError, match="cycle"):
        tree.set(RigidTransform.identity("tcp", "base"))
    with pytest.raises(FrameMismatchError, match="children"):
        tree.remove("base")
    tree.remove("object")
    assert "object" not in tree
