"""00 - frames: named rigid transforms and the frame tree.

Shows the one transform convention of mobigrasp: ``T_a_b`` maps points from frame b into
frame a, compositions must chain (``T_a_b @ T_b_c``), and the frame tree answers the transform
between any two frames.
"""

from __future__ import annotations

import numpy as np

from mobigrasp.errors import FrameMismatchError
from mobigrasp.geometry import FrameTree, RigidTransform


def main() -> dict[str, object]:
    T_world_camera = RigidTransform.from_axis_angle(
        [0.0, 0.0, np.pi / 2], [1.0, 0.0, 1.5], "world", "camera"
    )
    T_camera_object = RigidTransform.from_rt(np.eye(3), [0.0, 0.1, 1.2], "camera", "object")
    T_world_object = T_world_camera @ T_camera_object
    try:
        T_camera_object @ T_world_camera
    except FrameMismatchError as e:
        print("refused:", e)
    tree = FrameTree("world")
    tree.set(T_world_camera)
    tree.set(T_camera_object)
    tree.set(RigidTransform.from_rt(np.eye(3), [0.0, -1.0, 0.0], "world", "base"))
    T_base_object = tree.get("base", "object")
    print(T_world_object)
    print(T_base_object)
    return {"T_world_object": T_world_object, "T_base_object": T_base_object}


if __name__ == "__main__":
    main()
