"""02 - perception on a real RGB-D frame: segment, identify and pose the YCB cracker box.

Loads the real cheezit frame of ../shared/data/real_rgbd (RealSense-like camera, 35-40 % of the
depth missing), imports the YCB cracker-box scan and a distractor, and runs the default
perception branch: tabletop segmentation, outlier removal, identification and 6-D pose.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from mobigrasp.objects import import_mesh, thesis_object
from mobigrasp.perception import detect_objects, load_frame


def shared_data() -> Path:
    here = Path(__file__).resolve().parents[1]
    return Path(os.environ.get("MOBIGRASP_SHARED", here.parent / "shared")) / "data"


def main(data: Path | None = None) -> dict[str, object]:
    data = data or shared_data()
    frame = load_frame(data / "real_rgbd" / "cheezit")
    ycb = data / "ycb"
    models = [
        import_mesh(
            ycb / "meshes" / "003_cracker_box_textured.gltf",
            name="003_cracker_box",
            sdf=ycb / "003_cracker_box.sdf",
        ),
        thesis_object("bottle"),
    ]
    detections = detect_objects(frame, models)
    for d in detections:
        est = d.identification.estimate
        where = "no pose" if est is None else f"at {est.T_camera_object.translation.round(3)} m"
        print(f"{d.label:>16s}  score {d.score:.2f}  {len(d.points)} points  {where}")
    return {"detections": detections}


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else None)
