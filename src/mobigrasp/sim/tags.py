"""AprilTag (tag36h11) images from the real code table, for textures on the simulated robot.

The bit patterns come from OpenCV's ``cv2.aruco.DICT_APRILTAG_36h11`` (the 587 codes of the
AprilTag 3 family); :func:`tag36h11_image` draws one as an 8 x 8 cell image (6 x 6 data cells
inside a one-cell black border) with an optional white quiet zone around it. The tag's *size*
as used by pose estimators (pupil_apriltags' ``tag_size``) is the side of the black square.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from mobigrasp.errors import SimulationError

__all__ = ["TAG36H11_COUNT", "tag36h11_image"]

TAG36H11_COUNT = 587
_CELLS = 8  # 6 data cells + a black border cell on each side


def tag36h11_image(tag_id: int, cell_px: int = 8, quiet_cells: int = 1) -> NDArray[np.uint8]:
    """The tag36h11 tag ``tag_id`` as a grey image (S, S) uint8 (0 black, 255 white).

    Args:
        tag_id: tag number in [0, 586].
        cell_px: pixels per tag cell.
        quiet_cells: white border width in cells around the black square (>= 0).

    Returns:
        (S, S) uint8 with ``S = (8 + 2 quiet_cells) cell_px``; row 0 is the tag's top edge as
        printed (the orientation detectors report corners against).
    """
    if not 0 <= int(tag_id) < TAG36H11_COUNT:
        raise SimulationError(f"tag36h11 id {tag_id} is outside [0, {TAG36H11_COUNT - 1}]")
    if cell_px < 1 or quiet_cells < 0:
        raise SimulationError(
            f"cell_px must be >= 1 and quiet_cells >= 0, got {cell_px}, {quiet_cells}"
        )
    import cv2

    dictionary = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11)
    cells = cv2.aruco.generateImageMarker(dictionary, int(tag_id), _CELLS, borderBits=1)
    cells = np.pad(cells, quiet_cells, constant_values=255)
    img = np.kron(cells, np.ones((cell_px, cell_px), dtype=np.uint8))
    return np.ascontiguousarray(img, dtype=np.uint8)
