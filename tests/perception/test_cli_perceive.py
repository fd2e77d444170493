"""``mobigrasp perceive`` on the real cheezit frame, a bag, and the simulation."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mobigrasp.cli.main import main
from mobigrasp.grasping.grasp_set import GraspSet
from mobigrasp.objects.library import ObjectLibrary
from mobigrasp.objects.model import ObjectModel


@pytest.fixture(scope="module")
def library(tmp_path_factory, cracker: ObjectModel) -> Path:
    root = tmp_path_factory.mktemp("lib")
    lib = ObjectLibrary(root)
    lib.add(cracker)
    n = 8
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, :3, :3] = Rotation.random(n, random_state=0).as_matrix()
    T[:, :3, 3] = np.asarray(cracker.points)[:: len(cracker.points) // n][:n]
    lib.save_grasps(cracker.name, GraspSet(T, np.full(n, 0.07), np.linspace(1, 0.2, n)))
    return root


def test_perceive_real_frame_json(library: Path, shared_data: Path, tmp_path: Path, capsys) -> None:
    frame = shared_data / "real_rgbd" / "cheezit"
    rc = main(
        [
            "perceive",
            "--frame",
            str(frame),
            "--library",
            str(library),
            "--out",
            str(tmp_path),
            "--json",
            "--object",
            "003_cracker_box",
        ]
    )
    out = json.loads(capsys.readouterr().out)
    assert rc == 0
    (det,) = [d for d in out["detections"] if d["label"] == "003_cracker_box"]
    assert det["accepted"] and det["reason"] == "accepted" and 0 < det["score"] <= 1
    T = np.array(det["pose"])
    assert T.shape == (4, 4) and np.allclose(T[3], [0, 0, 0, 1])
    assert out["robot_pose"] is None and "no tag" in out["robot_pose_reason"]
    rows = np.loadtxt(tmp_path / "grasps_003_cracker_box_camera.txt")
    lib = ObjectLibrary(library)
    g = lib.load_grasps("003_cracker_box").sorted()
    expect = np.einsum("ij,njk->nik", T, g.poses)[:, :3, :].reshape(-1, 12)
    assert rows.shape == (8, 14) and np.allclose(rows[:, :12], expect, atol=1e-5)
    assert (tmp_path / "overlay.png").exists()


def test_perceive_plain_text(library: Path, shared_data: Path, tmp_path: Path, capsys) -> None:
    rc = main(
        [
            "perceive",
            "--frame",
            str(shared_data / "real_rgbd" / "blue_mug"),
            "--library",
            str(library),
            "--out",
            str(tmp_path),
        ]
    )
    text = capsys.readouterr().out
    assert rc == 0 and "unknown" in text and "robot: not localised" in text


def test_perceive_bag_without_topics(tmp_path: Path, capsys) -> None:
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    with Writer(tmp_path / "bag", version=8) as w:
        c = w.add_connection("/chatter", "std_msgs/msg/String", typestore=ts)
        msg = ts.types["std_msgs/msg/String"](data="hi")
        w.write(c, 1, ts.serialize_cdr(msg, msg.__msgtype__))
    rc = main(["perceive", "--bag", str(tmp_path / "bag"), "--out", str(tmp_path / "o"), "--json"])
    captured = capsys.readouterr()
    assert rc == 1
    err = json.loads(captured.out)
    assert err["error"] == "PerceptionError" and "/chatter" in err["message"]


@pytest.mark.slow
def test_perceive_sim(tmp_path: Path, capsys, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)  # no ./objects here: the scene's own objects are the candidates
    rc = main(["perceive", "--sim", "1", "--out", str(tmp_path / "o"), "--json"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0
    labels = sorted(d["label"] for d in out["detections"])
    assert labels == ["bottle", "box", "carton"]
    T = np.array(out["robot_pose"])
    T_true = np.array(out["robot_pose_truth"])
    assert np.linalg.norm(T[:3, 3] - T_true[:3, 3]) < 0.02
