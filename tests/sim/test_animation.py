"""The evaluation's animation: frame size and count, both arms, cables coloured by force, the GIF."""

from __future__ import annotations

import dataclasses
import logging

import numpy as np
import pybullet
import pytest
from PIL import Image

from tests.shipped import shipped_config
from pipeline.evaluate import rollout
from pipeline.evaluate.animation import Layout, episode_frames, write_gif
from pipeline.evaluate.config import EvaluateConfig
from pipeline.evaluate.run import animation_frames, sim_for
from pipeline.sim.baselines import make_controller
from pipeline.sim.bullet import cable_colours, fit_camera
from pipeline.sim.exo import CableExo
from pipeline.sim.references import load_references, make_reference_parquet
from pipeline.sim.env_config import sim_with

FRAMES = 12  # the default animation has 80; size is checked per frame


@pytest.fixture(scope="module")
def sim():
    return sim_for("oracle", sim_with())


@pytest.fixture(scope="module")
def episode(tmp_path_factory, sim):
    """The oracle's episode on a synthetic elbow-flexion recording."""
    path = make_reference_parquet(tmp_path_factory.mktemp("ref"), movements=("elbow_flexion",), takes=1, n_steps=40)
    refs = load_references([path])
    env = rollout.make_env(refs, sim, "EFE", shipped_config(EvaluateConfig))
    (ep,) = rollout.run_round(env, make_controller("oracle", env), 10_000, "oracle", "EFE", 0, refs)
    env.close()
    return ep


@pytest.fixture(scope="module")
def frames(episode, sim):
    cfg = shipped_config(EvaluateConfig, gif_frames=FRAMES)
    return animation_frames(episode, sim, cfg)


def _is_cable_colour(img: np.ndarray) -> np.ndarray:
    """Pixels of the cable colour near F_max (red; the orange attachment markers are not), [H, W] bool."""
    r, g, b = (img[..., c].astype(int) for c in range(3))
    return (r > 190) & (g < 80) & (b < 60)


def test_gif_of_the_evaluation_is_at_least_640_by_480_with_one_frame_per_step_and_small(frames, tmp_path):
    cfg = shipped_config(EvaluateConfig)
    assert (cfg.gif_width, cfg.gif_height) == (640, 480)
    assert len(frames) == FRAMES and all(f.shape == (480, 640, 3) and f.dtype == np.uint8 for f in frames)
    path = tmp_path / "arm.gif"
    write_gif(path, frames, cfg.gif_fps)
    with Image.open(path) as gif:
        assert gif.size == (640, 480) and gif.n_frames == FRAMES and gif.info["loop"] == 0
        assert gif.info["duration"] == 1000 // cfg.gif_fps
    # the default 80 frames stay under 3 MB: the first frame is whole, later ones only what changed
    assert path.stat().st_size < 3e6 * FRAMES / cfg.gif_frames


def test_frames_show_the_loaded_cables_only_on_the_exoskeleton_side(episode, sim):
    layout = Layout(640, 480)
    pw, ph = layout.panel
    f_max = CableExo(sim.physics.exo, sim.physics.body.hand_length).f_max
    full = dataclasses.replace(episode, forces=np.broadcast_to(f_max, episode.forces.shape).copy())
    idle = dataclasses.replace(episode, forces=np.zeros_like(episode.forces))
    (loaded,) = episode_frames(full, sim.physics, 1)
    (unloaded,) = episode_frames(idle, sim.physics, 1)
    panels = slice(layout.header, layout.header + ph)
    bar_rows = slice(layout.header + ph - ph // 5, layout.header + ph)  # the colour bar's corner
    left = _is_cable_colour(loaded[panels, :pw])
    left[-(ph // 5):, : pw // 2] = False
    assert left.sum() > 50
    idle_left = _is_cable_colour(unloaded[panels, :pw])
    idle_left[-(ph // 5):, : pw // 2] = False
    assert idle_left.sum() == 0
    assert _is_cable_colour(loaded[panels, pw:]).sum() == 0  # the twin has no cables
    assert _is_cable_colour(loaded[bar_rows, : pw // 2]).sum() > 0  # the colour bar


def test_frames_differ_in_time_stamp_arm_and_trace(frames):
    layout = Layout(640, 480)
    pw, ph = layout.panel
    a, b = frames[0].astype(int), frames[-1].astype(int)
    header, strip = slice(0, layout.header), slice(layout.header + ph, None)
    assert np.abs(a[header, -pw // 2 :] - b[header, -pw // 2 :]).sum() > 0  # the time stamp
    assert np.abs(a[strip] - b[strip]).sum() > 0  # the trace grows, the cursor moves
    assert np.abs(a[layout.header : layout.header + ph] - b[layout.header : layout.header + ph]).sum() > 0


def test_a_failing_renderer_leaves_no_frames_and_a_warning(episode, sim, monkeypatch, caplog):
    import pipeline.evaluate.run as run

    def broken(*args, **kwargs):
        raise RuntimeError("no display")

    monkeypatch.setattr(run, "episode_frames", broken)
    with caplog.at_level(logging.WARNING):
        assert animation_frames(episode, sim, shipped_config(EvaluateConfig, gif_frames=4)) == []
    assert "no animation" in caplog.text
    assert animation_frames(episode, sim, shipped_config(EvaluateConfig, gif_frames=0)) == []


def test_fitted_camera_holds_every_point_in_the_image():
    rng = np.random.default_rng(0)
    points = rng.uniform([-0.2, -1.2, 0.2], [0.9, 0.1, 1.8], (50, 3))
    cam = fit_camera(points, aspect=4 / 3)
    view = np.array(pybullet.computeViewMatrix(cam.eye, cam.target, (0, 0, 1))).reshape(4, 4).T
    proj = np.array(pybullet.computeProjectionMatrixFOV(cam.fov_deg, 4 / 3, 0.1, 10.0)).reshape(4, 4).T
    clip = np.hstack([points, np.ones((50, 1))]) @ (proj @ view).T
    ndc = clip[:, :2] / clip[:, 3:]
    assert np.abs(ndc).max() < 1.0 and np.abs(ndc).max() > 0.6  # inside, and not lost in the middle


def test_cable_colours_run_from_grey_through_yellow_to_red():
    grey, yellow, red = cable_colours(np.array([0.0, 0.5, 1.0]))
    assert grey[0] == grey[1] == grey[2] and yellow[0] > 200 and yellow[1] > 150 and yellow[2] < 50
    assert red[0] > 200 and red[1] < 60 and red[2] < 60
    np.testing.assert_array_equal(cable_colours(np.array([-1.0, 2.0])), [grey, red])
