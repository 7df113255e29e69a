"""The camera pipeline (rlbench/suite/perception.py) on the goalkeeper's overhead camera.

Stated bounds, for the default 128 x 96 image (1.20 cm per pixel on the ball's plane z = r, the
2 cm ball covers about 9 pixels), over 200 random ball positions on the field where nothing
hides the ball (the keeper's arm turned away from it; not under a goal post, which is visual
only, so a ball by the goal line can sit beneath it):
- DETECTION: the centroid of the rendered ball's segmented pixels lies within 0.4 px of the
  true ball centre projected through the camera model (rms <= 0.15 px, mean bias <= 0.05 px:
  no half-pixel convention error), i.e. within 5 mm on the table after pixel-to-table mapping;
- PROJECTION MODE: the exact silhouette centroid (no rendering) lies within 0.3 px of the
  rendered one (MuJoCo draws the sphere as a polygon of 28 slices x 16 stacks inscribed in it,
  so the rendered silhouette loses up to two edge pixels: measured 0.25 px at most over 2000
  such positions, 0 px in 90 % of them); over whole shots the two modes' estimates (same noise draws) differ by at most
  3 mm in position and 0.1 m/s in velocity.
- WINDOWED RENDERING: the rendered mode renders only the tracking window, and only the geoms
  that can be in front of the ball; its measurement equals, to the bit, the segmentation of the
  whole frame of the whole scene, on every frame of whole shots.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from rlbench import suite
from rlbench.suite.perception import (BallPerception, ColourRule, ConstantVelocityKalman, PerceptionConfig, PinholeCamera,
                                detect_ball)
from rlbench.suite import goalkeeper
from rlbench.suite.rendering import FrameRenderer

RADIUS = 0.02
TS = goalkeeper.CONTROL_TIMESTEP
DETECTION_MAX_PX, DETECTION_RMS_PX, DETECTION_BIAS_PX, DETECTION_MAX_M = 0.4, 0.15, 0.05, 0.005
PROJECTION_MAX_PX, ESTIMATE_POSITION_M, ESTIMATE_VELOCITY_MS = 0.3, 0.003, 0.1


@pytest.fixture(scope="module")
def physics():
    return goalkeeper.Physics.from_xml_path(str(goalkeeper.model_path("goalkeeper")))


@pytest.fixture(scope="module")
def perception(physics):
    pipeline = BallPerception(physics, PerceptionConfig(), TS)
    pipeline.reset(physics, np.zeros(4), np.ones(4), np.random.default_rng(0))
    yield pipeline
    pipeline.close()


def place_ball(physics, x, y, keeper_angle=0.0):
    physics.set_shot(np.array([x, y]), np.zeros(2))
    physics.set_keeper(keeper_angle)
    physics.forward()


def field_positions(n, seed):
    rng = np.random.default_rng(seed)
    return np.stack([rng.uniform(0.0, 1.25, n), rng.uniform(-0.42, 0.42, n)], axis=1)


def unoccluded_positions(physics, n, seed):
    """Field positions clear of the goal posts (ball radius + post radius + 5 mm from their axes)."""
    positions, clear = field_positions(2 * n, seed), np.ones(2 * n, dtype=bool)
    for post in ("post_left", "post_right"):
        geom = physics.model.ptr.geom(post)
        distance = np.hypot(positions[:, 0] - geom.pos[0], positions[:, 1] - geom.pos[1])
        clear &= distance > RADIUS + geom.size[0] + 0.005
    return positions[clear][:n]


def ball_touches_arm(physics):
    ball, arm = physics.model.ptr.geom("ball").id, physics.model.ptr.geom("arm").id
    return any({first, second} == {ball, arm} for first, second in physics.data.contact.geom[:physics.data.ncon].tolist())


def test_intrinsics_and_pose_come_from_the_model_camera(physics, perception):
    camera = perception.camera
    focal = 48.0 / math.tan(math.radians(40.0) / 2.0)          # (H/2) / tan(fovy/2)
    assert camera.focal == pytest.approx(focal, rel=1e-12)
    np.testing.assert_array_equal(camera.intrinsics(), [[focal, 0, 64.0], [0, focal, 48.0], [0, 0, 1]])
    np.testing.assert_allclose(camera.position, [0.525, 0.0, 1.6], atol=1e-12)
    np.testing.assert_allclose(camera.rotation, np.eye(3), atol=1e-12)   # looking straight down
    assert camera.metres_per_pixel(RADIUS) == pytest.approx((1.6 - RADIUS) / focal, rel=1e-12)


def test_pixel_to_table_inverts_the_projection(perception):
    camera, rng = perception.camera, np.random.default_rng(1)
    points = np.column_stack([rng.uniform(-0.2, 1.3, 500), rng.uniform(-0.5, 0.5, 500), np.full(500, RADIUS)])
    np.testing.assert_allclose(camera.pixel_to_plane(camera.project(points), RADIUS), points, atol=1e-12)
    pixels = np.column_stack([rng.uniform(0, 128, 500), rng.uniform(0, 96, 500)])
    np.testing.assert_allclose(camera.project(camera.pixel_to_plane(pixels, 0.0)), pixels, atol=1e-9)
    # a tilted camera, too: the ray model is not tied to the overhead pose
    tilted = PinholeCamera(160, 120, 150.0, np.array([0.3, -1.0, 1.2]),
                           np.linalg.qr(np.array([[1.0, 0.2, 0.1], [0.0, 0.8, 0.6], [0.0, -0.6, 0.8]]))[0])
    ahead = tilted.pixel_to_plane(np.array([[80.0, 90.0], [10.0, 100.0]]), 0.0)
    np.testing.assert_allclose(tilted.project(ahead), [[80.0, 90.0], [10.0, 100.0]], atol=1e-9)


def test_the_silhouette_is_every_pixel_whose_centre_ray_meets_the_sphere(perception):
    """The silhouette looks only near the sphere's image and reads its rays from the camera's
    table; over the whole image, pixel by pixel, the same pixels and the same centroid bits."""
    tilted = PinholeCamera(160, 120, 150.0, np.array([0.3, -1.0, 1.2]),
                           np.linalg.qr(np.array([[1.0, 0.2, 0.1], [0.0, 0.8, 0.6], [0.0, -0.6, 0.8]]))[0])
    rng = np.random.default_rng(7)
    for camera in (perception.camera, tilted):
        width, height = camera.width, camera.height
        by_row = np.stack([camera.rays(np.column_stack([np.arange(width) + 0.5, np.full(width, i + 0.5)]))
                           for i in range(height)])          # one image row per call
        assert np.array_equal(camera.pixel_rays, by_row)
        centres_px = np.stack(np.meshgrid(np.arange(width) + 0.5, np.arange(height) + 0.5), axis=-1).reshape(-1, 2)
        for _ in range(300):
            radius = rng.uniform(0.01, 0.08)
            pixel = rng.uniform([-5.0, -5.0], [width + 5.0, height + 5.0])      # some only partly in the image
            centre = camera.pixel_to_plane(pixel[None], radius)[0]
            offset = centre - camera.position
            along = by_row.reshape(-1, 3) @ offset
            inside = (offset @ offset - along ** 2 <= radius ** 2) & (along > 0.0)
            centroid, count = camera.sphere_silhouette_centroid(centre, radius)
            assert count == int(inside.sum())
            if count:
                assert np.array_equal(centroid, centres_px[inside].mean(axis=0))
            else:
                assert centroid is None


def test_rendered_detection_is_within_the_stated_bound(physics, perception):
    camera = perception.camera
    errors, table_errors, silhouette_gaps = [], [], []
    for x, y in unoccluded_positions(physics, 200, seed=2):
        place_ball(physics, x, y, keeper_angle=-1.1 * np.sign(y))     # the arm turned away from the ball
        assert not ball_touches_arm(physics)
        centroid, pixels = detect_ball(perception.render(physics.data))
        assert centroid is not None and pixels >= 5
        truth = np.array([x, y, RADIUS])
        errors.append(centroid - camera.project(truth[None])[0])
        table_errors.append(np.linalg.norm(camera.pixel_to_plane(centroid[None], RADIUS)[0] - truth))
        silhouette, _ = camera.sphere_silhouette_centroid(truth, RADIUS)
        silhouette_gaps.append(np.abs(silhouette - centroid).max())
    errors = np.array(errors)
    assert np.abs(errors).max() <= DETECTION_MAX_PX
    assert np.sqrt((errors ** 2).mean(axis=0)).max() <= DETECTION_RMS_PX
    assert np.abs(errors.mean(axis=0)).max() <= DETECTION_BIAS_PX
    assert max(table_errors) <= DETECTION_MAX_M
    assert max(silhouette_gaps) <= PROJECTION_MAX_PX


def test_nothing_else_on_the_table_is_ball_coloured(physics, perception):
    for angle in (-1.1, -0.5, 0.0, 0.7, 1.1):
        place_ball(physics, 0.5, 0.0, keeper_angle=angle)
        physics.named.data.qpos["ball"][:3] = [0.5, 0.0, -0.3]     # under the table: out of sight
        physics.forward()
        assert detect_ball(perception.picture(physics.data)) == (None, 0)
        assert perception.camera.sphere_silhouette_centroid(np.array([5.0, 0.0, RADIUS]), RADIUS) == (None, 0)


def test_sensing_leaves_out_only_what_lies_below_the_ball(physics, perception):
    model = physics.model.ptr
    left_out = {model.geom(i).name for i in np.flatnonzero(~perception._sensing)}
    assert left_out == {"floor", "table", "table_body", "goal_line", "launch_line", "motor_housing"}


def test_the_picture_is_the_camera_frame_of_the_whole_scene(physics, perception):
    """The picture (videos, and what the windowed measurement is checked against) is the frame
    a plain renderer of the same render settings draws, the skybox included (never in view)."""
    model = perception._frame_renderer().model
    place_ball(physics, 0.4, 0.1, keeper_angle=0.3)
    with FrameRenderer(model, 128, 96, "overhead") as plain:
        groups = model.geom_group.copy()
        model.geom_group[:] = physics.model.ptr.geom_group
        expected = plain.render(physics.data)
        model.geom_group[:] = groups
    np.testing.assert_array_equal(perception.picture(physics.data), expected)


def test_a_region_render_is_the_crop_of_the_frame(physics, perception):
    place_ball(physics, 0.8, -0.2, keeper_angle=-0.6)
    renderer, option = perception._frame_renderer(), perception._options[1]
    frame = renderer.render(physics.data, option=option)
    for left, top, width, height in [(0, 0, 128, 96), (40, 30, 24, 24), (0, 81, 17, 15), (101, 3, 27, 40), (64, 48, 1, 1)]:
        crop = renderer.render(physics.data, region=(left, top, width, height), option=option)
        np.testing.assert_array_equal(crop, frame[top:top + height, left:left + width])
    with pytest.raises(ValueError, match="not inside"):
        renderer.render(physics.data, region=(120, 0, 10, 10))


def test_windowed_measurement_is_the_whole_frame_segmentation_over_whole_shots():
    env = shot_env()
    windowed, frames = 0, 0
    voltages = np.random.default_rng(6).uniform(-12, 12, 1000)
    for _ in range(4):
        step = env.reset()
        pipeline = env.task.perception
        while not step.last():
            step = env.step(voltages[frames:frames + 1])
            frames += 1
            windowed += pipeline.window() is not None
            whole = detect_ball(pipeline.picture(env.physics.data))
            centroid, pixels = pipeline.measure(env.physics)
            assert pixels == whole[1]
            np.testing.assert_array_equal(centroid, whole[0])
    assert windowed >= 0.9 * frames     # the window is used: only an episode's first frames are whole


def test_colour_rule_thresholds():
    image = np.array([[[200, 60, 20], [200, 120, 20], [70, 10, 10], [120, 40, 66]]], dtype=np.uint8)
    np.testing.assert_array_equal(ColourRule().mask(image), [[True, False, False, True]])


def test_kalman_filter_converges_on_exact_constant_velocity():
    kalman = ConstantVelocityKalman(acceleration_psd=0.05, measurement_std=0.003)
    kalman.reset(np.array([1.0, 0.0, -1.0, 0.0]), np.array([0.05, 0.2, 0.6, 0.4]), 0.0)
    truth = lambda t: np.array([1.1 - 2.0 * t, 0.1 + 0.3 * t])   # noqa: E731
    for k in range(40):
        kalman.predict_to(k * TS)
        kalman.update(truth(k * TS))
    np.testing.assert_allclose(kalman.mean, [*truth(39 * TS), -2.0, 0.3], atol=1e-4)
    np.testing.assert_allclose(kalman.extrapolate(1.0)[:2], truth(1.0), atol=1e-3)
    with pytest.raises(ValueError, match="backwards"):
        kalman.predict_to(0.0)


def shot_env(**options):
    return suite.load("goalkeeper", "block", {"random": 3, **options})


def test_latency_holds_measurements_back():
    env = shot_env(perception="projected", camera_latency=5 * TS, pixel_noise=0.0)
    observation = env.reset().observation
    prior, _ = env.task.prior()
    pipeline = env.task.perception
    for step in range(1, 6):   # no frame has arrived: the prior, extrapolated
        assert observation["ball_x"][0] == pytest.approx(prior[0] + (step - 1) * TS * prior[2], abs=1e-12)
        assert observation["ball_vx"][0] == prior[2]
        observation = env.step(np.zeros(1)).observation
    assert pipeline.filter.time == 0.0                                # frame 0 fused at step 5
    assert observation["ball_x"][0] != pytest.approx(prior[0] + 5 * TS * prior[2], abs=1e-3)
    observation = env.step(np.zeros(1)).observation
    assert pipeline.filter.time == pytest.approx(TS)                 # frame 1 at step 6 ...
    assert observation["ball_vx"][0] != prior[2]                      # ... gives a velocity


def test_frame_rate_option_skips_control_steps():
    env = shot_env(perception="projected", camera_fps=25.0)
    env.reset()
    captured = []
    for _ in range(6):
        env.step(np.zeros(1))
        captured.append(env.task.perception.last_frame.step)
    assert captured == [0, 2, 2, 4, 4, 6]
    with pytest.raises(ValueError, match="camera_fps"):
        shot_env(camera_fps=30.0)


def test_pixel_noise_has_the_stated_std(physics):
    pipeline = BallPerception(physics, PerceptionConfig(mode="projected", noise_px=0.5), TS)
    rng = np.random.default_rng(4)
    place_ball(physics, 0.6, 0.1)
    pipeline.reset(physics, np.zeros(4), np.ones(4), rng)
    centroids = []
    for _ in range(2000):
        pipeline.advance(physics, rng)
        centroids.append(pipeline.last_frame.centroid)
    assert np.std(centroids, axis=0) == pytest.approx([0.5, 0.5], rel=0.06)


def test_projection_mode_agrees_with_the_rendered_pipeline():
    """Same shots, same noise draws, same (open-loop) voltages: the two modes see the same."""
    envs = {mode: shot_env(perception=mode) for mode in ("rendered", "projected")}
    voltages = np.random.default_rng(5).uniform(-12, 12, 200)
    for _ in range(3):
        runs = {}
        for mode, env in envs.items():
            steps, centroids = [env.reset()], []
            while not steps[-1].last():
                steps.append(env.step(voltages[len(steps) - 1:len(steps)]))
                centroids.append(env.task.perception.last_frame.centroid)
            runs[mode] = (np.array([np.concatenate(list(s.observation.values()))[:4] for s in steps]), np.array(centroids))
        (rendered, rendered_px), (projected, projected_px) = runs["rendered"], runs["projected"]
        assert rendered.shape == projected.shape
        assert np.abs(rendered_px - projected_px).max() <= PROJECTION_MAX_PX
        assert np.abs(rendered[:, :2] - projected[:, :2]).max() <= ESTIMATE_POSITION_M
        assert np.abs(rendered[:, 2:] - projected[:, 2:]).max() <= ESTIMATE_VELOCITY_MS


@pytest.mark.parametrize("options, message", [
    ({"mode": "camera"}, "perception mode"), ({"width": 127}, "even"), ({"frame_every": 0}, "frame_every"),
    ({"latency_steps": -1}, "latency_steps"), ({"noise_px": -0.1}, "noise_px")])
def test_bad_configuration_is_a_clear_error(options, message):
    with pytest.raises(ValueError, match=message):
        PerceptionConfig(**options)
