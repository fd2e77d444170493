"""The viewer in a real browser: Debian's Chromium, headless, driven by Playwright through its
``executable_path`` (no browser download; ``scripts/setup.sh`` installs chromium).

The page is opened on a viewer of the simulated cell, the plan button is clicked in the page,
and the browser's own renders show that the cloud, the robot and the grasps are drawn: each
layer hidden in turn changes the rendered pixels. Every wait has a time limit.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("playwright", reason="the dev extra (playwright) is not installed")
from mobigrasp.viz.browser import find_chromium, launch, open_viewer_page

if find_chromium() is None:
    pytest.skip(
        "Debian's chromium is not installed (scripts/setup.sh installs it)", allow_module_level=True
    )


def _until(condition: Callable[[], bool], timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            pytest.fail(f"timed out after {timeout:.0f} s waiting for {what}")
        time.sleep(0.05)


@pytest.fixture(scope="module")
def viewer(live_session: Any) -> Iterator[Any]:
    session = live_session(8_000)
    yield session
    session.close()
    session.view.close()


@pytest.fixture(scope="module")
def page(viewer: Any) -> Iterator[Any]:
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = launch(p)
        try:
            yield open_viewer_page(browser, viewer.view, 560, 350)
        finally:
            browser.close()


def _render(view: Any, camera: tuple[Any, Any, float], n: int = 3) -> np.ndarray:
    """The browser's render of the scene from one fixed ``camera`` (wxyz, position, fov), the
    per-pixel median of ``n``: on a loaded CI machine two renders of the same scene have come
    back thousands of pixels apart, so no single render is the reference."""
    client = next(iter(view.server.get_clients().values()))
    wxyz, position, fov = camera
    shots = [
        client.get_render(
            height=270, width=360, wxyz=wxyz, position=position, fov=fov, timeout=60.0
        )
        for _ in range(n)
    ]
    return np.median(np.stack(shots), axis=0).astype(np.int16)


def test_the_page_shows_the_cell_and_plans_on_a_click(
    viewer: Any, page: Any, tmp_path: Path
) -> None:
    view = viewer.view
    client = next(iter(view.server.get_clients().values()))
    client.camera.position = (2.2, -1.0, 2.0)
    client.camera.look_at = (0.3, 0.8, 0.6)
    assert view.acknowledged(timeout=60.0) == 1  # the browser has the cloud and the robot
    assert view.drawn["grasps"] == 0

    page.get_by_role("button", name="Perceive + plan").click()
    _until(lambda: viewer.runs == 1, 180, "the plan started from the page")
    assert viewer.result.status == "planned", viewer.result.reason
    assert view.drawn["grasps"] > 1 and "/grasps/chosen" in {h.name for h in view._nodes["grasps"]}
    assert view.acknowledged(timeout=60.0) == 1
    _until(lambda: "planned" in page.inner_text("body"), 60, "the panel to show the result")

    shot = tmp_path / "viewer.png"
    page.screenshot(path=str(shot), timeout=120_000)
    import cv2

    img = cv2.imread(str(shot))
    assert img is not None and img.shape[:2] == (350, 560)
    scene = img[:, : int(560 * 0.4)]  # left of the panel: the 3-D canvas
    assert np.mean(np.any(scene < 235, axis=2)) > 0.2  # far from the empty white canvas

    # each layer, hidden, takes its pixels out of the browser's own render. On a loaded CI
    # machine two renders of the same scene have differed by up to 6 % of their pixels; those
    # pixels count for no layer, and each layer must change at least 20 of the others (the
    # grasps drawn from 2.2 m cover about 0.1 %)
    camera = (np.array(client.camera.wxyz), np.array(client.camera.position), client.camera.fov)
    full = [_render(view, camera) for _ in range(2)]
    unstable = _differ(full[0], full[1])
    assert unstable.mean() < 0.25, f"two renders of one scene differ in {unstable.mean():.0%}"
    for layer in ("cloud", "robot", "grasps"):
        view.set_visible(layer, False)
        assert view.acknowledged(timeout=60.0) == 1
        without = _render(view, camera)
        view.set_visible(layer, True)
        changed = _differ(full[0], without) & _differ(full[1], without) & ~unstable
        n = int(changed.sum())
        assert n >= 20, f"hiding {layer} changed {n} pixels ({int(unstable.sum())} unstable)"


def _differ(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(H, W) bool: pixels of two renders more than 30 apart in a channel."""
    return np.any(np.abs(a - b) > 30, axis=2)  # type: ignore[no-any-return]
