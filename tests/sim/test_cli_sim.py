"""``mobigrasp sim show`` writes the four images."""

from __future__ import annotations

import cv2
import numpy as np

from mobigrasp.cli.main import main


def test_sim_show_writes_images(tmp_path, capsys) -> None:
    scene = tmp_path / "scene.toml"
    scene.write_text('objects = ["box"]\n')
    out = tmp_path / "out"
    assert (
        main(
            [
                "sim",
                "show",
                "--scene",
                str(scene),
                "--seed",
                "3",
                "--mode",
                "672x376",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    printed = capsys.readouterr().out
    for name in ("rgb", "depth", "masks", "scene"):
        path = out / f"{name}.png"
        assert str(path) in printed
        img = cv2.imread(str(path))
        assert img is not None and img.std() > 5
    assert cv2.imread(str(out / "rgb.png")).shape == (376, 672, 3)
    masks = cv2.imread(str(out / "masks.png"))
    assert len(np.unique(masks.reshape(-1, 3), axis=0)) >= 4  # background, box, table, robot


def test_sim_show_unknown_mode_fails_cleanly(tmp_path, capsys) -> None:
    assert main(["sim", "show", "--mode", "640x480", "--out", str(tmp_path)]) == 1
    assert "672x376" in capsys.readouterr().err
