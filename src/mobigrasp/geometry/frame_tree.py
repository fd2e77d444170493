"""A tree of named frames answering "what is T_a_b" for any two frames in it.

Each edge stores ``T_parent_child``; a query walks both frames up to their common ancestor and
composes the edges, so every transform planning uses comes from one place. Edges can be updated
(for example ``base`` in ``world`` each time the tags are seen).
"""

from __future__ import annotations

from mobigrasp.errors import FrameMismatchError, UnknownFrameError
from mobigrasp.geometry.transform import RigidTransform

__all__ = ["FrameTree"]


class FrameTree:
    """Frames linked by rigid transforms, rooted at ``root``.

    Example:
        >>> tree = FrameTree("world")
        >>> tree.set(RigidTransform.identity("world", "camera"))
        >>> tree.get("camera", "world").name
        'T_camera_world'
    """

    def __init__(self, root: str = "world") -> None:
        self.root = root
        self._parent: dict[str, str] = {}
        self._edge: dict[str, RigidTransform] = {}

    @property
    def frames(self) -> list[str]:
        """All frame names, the root first."""
        return [self.root, *self._parent]

    def __contains__(self, frame: str) -> bool:
        return frame == self.root or frame in self._parent

    def set(self, T_parent_child: RigidTransform) -> None:
        """Add or replace the edge ``parent -> child``; the parent must exist already.

        A frame keeps one parent: re-setting it under another parent moves it (and its subtree),
        unless that would make a cycle.
        """
        parent, child = T_parent_child.parent, T_parent_child.child
        if parent not in self:
            raise UnknownFrameError(self._unknown(parent))
        if child == self.root:
            raise FrameMismatchError(f"the root frame '{self.root}' cannot get a parent")
        node: str | None = parent
        while node is not None:
            if node == child:
                raise FrameMismatchError(f"setting {T_parent_child.name} would make a cycle")
            node = self._parent.get(node)
        self._parent[child] = parent
        self._edge[child] = T_parent_child

    def remove(self, frame: str) -> None:
        """Remove a leaf frame."""
        if frame not in self._parent:
            raise UnknownFrameError(self._unknown(frame))
        if any(p == frame for p in self._parent.values()):
            raise FrameMismatchError(f"frame '{frame}' has children; remove them first")
        del self._parent[frame], self._edge[frame]

    def parent_of(self, frame: str) -> str | None:
        if frame not in self:
            raise UnknownFrameError(self._unknown(frame))
        return self._parent.get(frame)

    def _to_root(self, frame: str) -> RigidTransform:
        if frame not in self:
            raise UnknownFrameError(self._unknown(frame))
        T = RigidTransform.identity(frame, frame)
        while frame != self.root:
            T = self._edge[frame] @ T
            frame = self._parent[frame]
        return T

    def get(self, a: str, b: str) -> RigidTransform:
        """``T_a_b``: the pose of frame ``b`` in frame ``a``."""
        return self._to_root(a).inverse() @ self._to_root(b)

    def _unknown(self, frame: str) -> str:
        return f"unknown frame '{frame}'; frames in the tree: {', '.join(self.frames)}"
