"""01 - an object and its grasps: the thesis' bottle with OnRobot RG6 grasps, drawn to a PNG.

Builds the bottle primitive (radius 0.0375 m, height 0.22 m), generates GPD-style RG6 grasps on
its surface cloud with an explicit seed and draws the best ones.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

from mobigrasp.grasping import GraspConfig, generate_grasps, rg6
from mobigrasp.objects import draw_object, thesis_object


def main(out: Path | None = None) -> dict[str, object]:
    out = out or Path(tempfile.mkdtemp())
    model = thesis_object("bottle")
    grasps = generate_grasps(model, rg6(), GraspConfig(num_samples=80, num_selected=50), seed=0)
    png = draw_object(model, grasps, out / "bottle_grasps.png", rg6())
    print(
        f"{model.name}: {len(model.points)} surface points, {len(grasps)} RG6 grasps, "
        f"best quality {grasps.quality.max():.2f}; picture: {png}"
    )
    return {"model": model, "grasps": grasps, "png": Path(png)}


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else None)
