"""mobigrasp: grasp known objects from a table with a mobile manipulator and a fixed RGB-D camera.

The package is split by domain (see docs/architecture.md). Importing :mod:`mobigrasp` is cheap:
heavy dependencies (MuJoCo, Open3D, OpenCV, Ray) load only in the subpackages that need them.
"""

from mobigrasp._version import __version__
from mobigrasp.errors import MobigraspError

__all__ = ["MobigraspError", "__version__"]
