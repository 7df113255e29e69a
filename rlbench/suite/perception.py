"""Camera-based ball perception: a pinhole model of a MuJoCo camera, colour-segmentation
detection, pixel-to-table mapping, a constant-velocity Kalman filter, and the pipeline that
turns camera frames into a ball position and velocity estimate.

Conventions
- Pixels: u to the right, v down; pixel (row i, column j) covers [j, j+1) x [i, i+1), so its
  centre is (j + 0.5, i + 0.5); the principal point is the image centre (W/2, H/2).
- Camera (MuJoCo's): it looks along its local -z, local x is image right, local y is image up;
  `data.cam_xmat` holds those axes as columns in world coordinates. MuJoCo's `fovy` is the
  vertical field of view, pixels are square, so the focal length in pixels is
  f = (H / 2) / tan(fovy / 2) for both axes.
- World and table coordinates are metres; the ball's centre moves in the plane z = r (radius r)
  above the table top z = 0, so pixels map back to that plane.

The pipeline (`BallPerception`), every camera frame (each `frame_every`-th control step):
1. a measurement of the ball's image position, by one of two modes with the same output:
   - `rendered`: the frame is rendered off-screen (`mujoco.Renderer` through
     `rlbench.suite.rendering.FrameRenderer`, no anti-aliasing, so a pixel is the ball's or not), the ball's
     pixels are segmented by colour (`ColourRule`) and their centroid taken. Only the part of
     the frame that can hold the ball is rendered (a tracking window, `BallPerception.measure`),
     and only the geoms that can be seen there in front of the table (`sensing_geoms`): the
     segmented pixels are those of the whole frame of the whole scene, which the window checks
     and falls back to;
   - `projected`: the same centroid computed without rendering: the pixels whose centre ray
     meets the ball's sphere (the exact silhouette at the camera's resolution, i.e. the same
     quantisation) and their centroid;
   then Gaussian pixel noise (`noise_px`, the same draws in both modes);
2. the measurement waits `latency_steps` control steps (processing and transfer delay);
3. it is mapped to the table plane (ray-plane intersection) and fed to the Kalman filter at its
   capture time; the estimate handed out is the filter's state extrapolated to the current
   time (so latency costs accuracy only while the velocity is still uncertain).
"""
from __future__ import annotations

import copy
import functools
import math
import weakref
from collections import deque
from dataclasses import dataclass
from typing import Literal

import mujoco
import numpy as np

from rlbench.suite.rendering import FrameRenderer

Mode = Literal["rendered", "projected"]
MODES = ("rendered", "projected")
WINDOW_SIGMAS = 4.0      # the tracking window reaches this many predicted position stds past the ball's image
WINDOW_MARGIN_PX = 2     # and this many pixels more
HIDDEN_GROUP = mujoco.mjNGROUP - 1   # the render model's geom group of the geoms segmentation never needs
_EYE2 = np.eye(2)


@dataclass(frozen=True)
class PinholeCamera:
    """A MuJoCo camera as a pinhole model: `focal` px, image `width` x `height` px, centre
    `position` (3,) m and `rotation` (3, 3) whose columns are the camera's x, y, z axes in world."""

    width: int
    height: int
    focal: float
    position: np.ndarray
    rotation: np.ndarray

    @classmethod
    def of(cls, model, data, camera: str, width: int, height: int) -> "PinholeCamera":
        """Camera `camera` of a (dm_control or raw) model with its pose in `data` (after forward)."""
        model, data = getattr(model, "ptr", model), getattr(data, "ptr", data)
        cam = model.camera(camera).id
        focal = (height / 2.0) / math.tan(math.radians(float(model.cam_fovy[cam])) / 2.0)
        return cls(int(width), int(height), focal, data.cam_xpos[cam].copy(), data.cam_xmat[cam].reshape(3, 3).copy())

    @property
    def principal_point(self) -> np.ndarray:
        return np.array([self.width / 2.0, self.height / 2.0])

    def intrinsics(self) -> np.ndarray:
        """K (3, 3): [u, v, 1]' ~ K [X, -Y, -Z]' for camera-frame coordinates (X, Y, Z)."""
        cx, cy = self.principal_point
        return np.array([[self.focal, 0.0, cx], [0.0, self.focal, cy], [0.0, 0.0, 1.0]])

    def to_camera(self, points: np.ndarray) -> np.ndarray:
        """World points (N, 3) in the camera frame (N, 3)."""
        return (np.asarray(points, dtype=np.float64) - self.position) @ self.rotation

    def project(self, points: np.ndarray) -> np.ndarray:
        """Pixel coordinates (N, 2) of world points (N, 3) in front of the camera."""
        local = self.to_camera(points)
        depth = -local[:, 2]
        cx, cy = self.principal_point
        return np.stack([cx + self.focal * local[:, 0] / depth, cy - self.focal * local[:, 1] / depth], axis=1)

    def rays(self, pixels: np.ndarray) -> np.ndarray:
        """Unit world directions (N, 3) of the rays through pixel coordinates (N, 2)."""
        pixels = np.asarray(pixels, dtype=np.float64)
        local = np.empty((len(pixels), 3))
        local[:, 0] = (pixels[:, 0] - self.width / 2.0) / self.focal
        local[:, 1] = -(pixels[:, 1] - self.height / 2.0) / self.focal
        local[:, 2] = -1.0
        directions = local @ self.rotation.T
        return directions / np.sqrt(np.add.reduce(directions * directions, axis=1, keepdims=True))   # np.linalg.norm's sum

    def pixel_to_plane(self, pixels: np.ndarray, height: float) -> np.ndarray:
        """World points (N, 3) where the rays through `pixels` (N, 2) meet the plane z = `height`."""
        directions = self.rays(pixels)
        if np.any(directions[:, 2] >= 0.0):
            raise ValueError("pixel_to_plane: a ray does not descend to the plane (camera must look down)")
        distance = (height - self.position[2]) / directions[:, 2]
        return self.position + distance[:, None] * directions

    def metres_per_pixel(self, height: float) -> float:
        """Size of one pixel on the plane z = `height` at the image centre, m."""
        optical_axis = -self.rotation[:, 2]
        return float((self.position[2] - height) / (-optical_axis[2]) / self.focal)

    @functools.cached_property
    def pixel_rays(self) -> np.ndarray:
        """(height, width, 3), read-only: `rays` through every pixel centre, row i and column j
        at [i, j]; one table for all cameras of the same image, focal length and pose (a vector
        env's copies, every episode of a camera fixed in the world). A row of `rays` does not
        depend on the others in its batch, so a slice of it is bitwise `rays` of those pixels."""
        return _pixel_rays(self.width, self.height, self.focal, self.position.tobytes(), self.rotation.tobytes())

    def sphere_silhouette_centroid(self, centre: np.ndarray, radius: float) -> tuple[np.ndarray | None, int]:
        """The centroid (2,) and pixel count of the pixels whose centre ray meets the sphere
        (`centre` (3,), `radius` m): the sphere's image at this resolution without anti-aliasing.
        (None, 0) when no pixel centre is covered."""
        centre = np.asarray(centre, dtype=np.float64)
        x, y, z = self.to_camera(centre[None])[0].tolist()
        depth = -z
        u, v = self.width / 2.0 + self.focal * x / depth, self.height / 2.0 - self.focal * y / depth   # `project`'s
        reach = int(math.ceil(self.focal * radius / max(depth - radius, 1e-9) * 1.5)) + 1
        left, right = max(int(u) - reach, 0), min(int(u) + reach + 1, self.width)
        top, bottom = max(int(v) - reach, 0), min(int(v) + reach + 1, self.height)
        if right <= left or bottom <= top:
            return None, 0
        offset = centre - self.position
        along = self.pixel_rays[top:bottom, left:right].reshape(-1, 3) @ offset
        inside = offset @ offset - along ** 2 <= radius ** 2
        inside &= along > 0.0
        count = int(inside.sum())
        if not count:
            return None, 0
        rows, cols = np.divmod(np.flatnonzero(inside), right - left)
        # the mean pixel centre: exact integer sums of half-pixels, one correctly rounded division
        return np.array([(2 * (int(cols.sum()) + left * count) + count) / (2 * count),
                         (2 * (int(rows.sum()) + top * count) + count) / (2 * count)]), count


@functools.lru_cache(maxsize=8)
def _pixel_rays(width: int, height: int, focal: float, position: bytes, rotation: bytes) -> np.ndarray:
    """`PinholeCamera.pixel_rays` of the camera with these parameters (pose as float64 bytes)."""
    camera = PinholeCamera(width, height, focal, np.frombuffer(position), np.frombuffer(rotation).reshape(3, 3))
    rows, cols = np.mgrid[0:height, 0:width]
    table = camera.rays(np.stack([cols.ravel() + 0.5, rows.ravel() + 0.5], axis=1)).reshape(height, width, 3)
    table.flags.writeable = False
    return table


@dataclass(frozen=True)
class ColourRule:
    """A pixel is the ball's when R >= `min_red` and R >= `ratio` G and R >= `ratio` B (0-255)."""

    min_red: int = 80
    ratio: float = 1.8

    def mask(self, image: np.ndarray) -> np.ndarray:
        rgb = np.asarray(image, dtype=np.int32)
        red, green, blue = rgb[..., 0], rgb[..., 1], rgb[..., 2]
        return (red >= self.min_red) & (red >= self.ratio * green) & (red >= self.ratio * blue)


def sensing_geoms(physics, ball_geom: int, camera: PinholeCamera) -> np.ndarray:
    """(ngeom,) bool: the geoms that can be seen in front of the ball (and the ball), for a ball
    on the table (centre at height r above its top z = 0) and the camera's pose in `physics`.

    The camera's rays meet the table at most theta off the vertical (theta: the image corners'
    rays), so a ray enters the ball above r (1 - sin theta); a geom fixed to the world whose
    highest point is below that cannot be in front of any point of the ball the camera sees
    (the table, the floor, the lines on the table). Geoms on moving bodies are always kept."""
    model, data = physics.model.ptr, physics.data.ptr
    radius = float(model.geom_size[ball_geom, 0])
    corners = np.array([[0.0, 0.0], [camera.width, 0.0], [0.0, camera.height], [camera.width, camera.height]])
    sin_theta = math.sqrt(max(1.0 - float(np.min(-camera.rays(corners)[:, 2])) ** 2, 0.0))
    lowest_seen = radius * (1.0 - sin_theta)
    rotation = data.geom_xmat.reshape(-1, 3, 3)[:, 2, :]               # each geom frame's axes' world z
    centre, half = model.geom_aabb[:, :3], model.geom_aabb[:, 3:]
    top = data.geom_xpos[:, 2] + np.einsum("gi,gi->g", rotation, centre) + np.einsum("gi,gi->g", np.abs(rotation), half)
    fixed = model.body_weldid[model.geom_bodyid] == 0
    return ~(fixed & (top < lowest_seen))


def box_corners(model, geoms: np.ndarray) -> np.ndarray:
    """(len(geoms), 8, 3): the corners of each geom's bounding box (`geom_aabb`), geom frame, m."""
    signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=np.float64)
    aabb = model.geom_aabb[geoms]
    return aabb[:, None, :3] + signs[None] * aabb[:, None, 3:]


def image_boxes(data, geoms: np.ndarray, corners: np.ndarray, camera: PinholeCamera) -> np.ndarray:
    """(len(geoms), 4): the pixel rectangle (u_min, u_max, v_min, v_max) that bounds each
    geom's image, from its box's projected `corners` (`box_corners`); the whole image plane
    (-inf, inf) where a corner lies behind the camera."""
    world = data.geom_xpos[geoms, None, :] + corners @ data.geom_xmat[geoms].reshape(-1, 3, 3).transpose(0, 2, 1)
    local = (world - camera.position) @ camera.rotation                    # (n, 8, 3) camera frame
    depth = -local[..., 2]
    behind = ~(depth > 1e-9).all(axis=1)
    depth = np.where(depth > 1e-9, depth, 1.0)
    u = camera.width / 2.0 + camera.focal * local[..., 0] / depth
    v = camera.height / 2.0 - camera.focal * local[..., 1] / depth
    boxes = np.stack([u.min(axis=1), u.max(axis=1), v.min(axis=1), v.max(axis=1)], axis=1)
    boxes[behind] = (-np.inf, np.inf, -np.inf, np.inf)
    return boxes


def spheres_meet(centres: np.ndarray, radii: np.ndarray, camera: PinholeCamera,
                 window: tuple[int, int, int, int]) -> np.ndarray:
    """(len(centres),) bool: whether each sphere (world `centres` (n, 3), `radii` (n,), m) can
    be seen in `window` (left, top, width, height) px: it meets every half-space through the
    camera centre that the window's sides bound (a sphere whose image meets the window always
    does; one beside it may too)."""
    left, top, width, height = window
    cx, cy, f = camera.width / 2.0, camera.height / 2.0, camera.focal
    normals = np.array([[f, 0.0, left - cx], [-f, 0.0, cx - left - width],     # in the camera frame:
                        [0.0, -f, top - cy], [0.0, f, cy - top - height]])      # u >= left, u <= right, ...
    reach = np.outer(radii, np.sqrt(np.add.reduce(normals * normals, axis=1)))
    return ((centres - camera.position) @ camera.rotation @ normals.T >= -reach).all(axis=1)


def boxes_meet(boxes: np.ndarray, window: tuple[int, int, int, int]) -> np.ndarray:
    """(len(boxes),) bool: whether each pixel rectangle (`image_boxes`) meets `window` (left,
    top, width, height) px."""
    left, top, width, height = window
    return ((boxes[:, 1] >= left) & (boxes[:, 0] <= left + width)
            & (boxes[:, 3] >= top) & (boxes[:, 2] <= top + height))


def mask_centroid(mask: np.ndarray, left: int = 0, top: int = 0) -> tuple[np.ndarray | None, int]:
    """The centroid (u, v) of a boolean mask's pixels (pixel centres) and their count; (None, 0)
    if empty. `left`, `top`: the mask's first column and row in the frame (the centroid is in
    frame pixels, computed from them, so a crop's centroid equals the frame's to the bit)."""
    rows, cols = np.nonzero(mask)
    count = int(rows.size)
    if count == 0:
        return None, 0
    # exact integer sums, one correctly rounded division: the bits of np.mean's
    return np.array([(int(cols.sum()) + left * count) / count + 0.5, (int(rows.sum()) + top * count) / count + 0.5]), count


def detect_ball(image: np.ndarray, rule: ColourRule = ColourRule()) -> tuple[np.ndarray | None, int]:
    """Colour-segmentation detection: the centroid (u, v) of the ball-coloured pixels and their count."""
    return mask_centroid(rule.mask(image))


class ConstantVelocityKalman:
    """Kalman filter of a point moving at constant velocity in a plane: state (x, y, vx, vy).

    Process noise: white acceleration of spectral density `acceleration_psd` (m^2/s^3) per axis,
    Q(dt) = q [[dt^3/3, dt^2/2], [dt^2/2, dt]] per axis; measurement: (x, y) with std
    `measurement_std` m per axis. The state lives at `time`; `predict_to` advances it.
    """

    def __init__(self, acceleration_psd: float, measurement_std: float):
        if not acceleration_psd > 0 or not measurement_std > 0:
            raise ValueError(f"Kalman filter: acceleration_psd and measurement_std must be > 0, got "
                             f"{acceleration_psd}, {measurement_std}")
        self.acceleration_psd = float(acceleration_psd)
        self.measurement_std = float(measurement_std)
        self.mean = np.zeros(4)
        self.covariance = np.eye(4)
        self.time = 0.0
        self._models: dict[float, tuple[np.ndarray, np.ndarray]] = {}   # (F, Q) by period dt
        self._measurement_cov = self.measurement_std ** 2 * np.eye(2)

    def reset(self, mean: np.ndarray, std: np.ndarray, time: float) -> None:
        self.mean = np.asarray(mean, dtype=np.float64).copy()
        self.covariance = np.diag(np.asarray(std, dtype=np.float64) ** 2)
        self.time = float(time)

    @staticmethod
    def transition(dt: float) -> np.ndarray:
        return np.block([[np.eye(2), dt * np.eye(2)], [np.zeros((2, 2)), np.eye(2)]])

    def process_noise(self, dt: float) -> np.ndarray:
        block = self.acceleration_psd * np.array([[dt ** 3 / 3, dt ** 2 / 2], [dt ** 2 / 2, dt]])
        return np.kron(block, np.eye(2))

    def extrapolate(self, time: float) -> np.ndarray:
        """The state mean at `time` (>= self.time), without changing the filter."""
        position, velocity = self.mean[:2], self.mean[2:]
        return np.concatenate([position + (time - self.time) * velocity, velocity])

    def predicted_position(self, time: float) -> tuple[np.ndarray, np.ndarray]:
        """The position's mean (2,) and covariance (2, 2) predicted at `time` (>= self.time),
        without changing the filter."""
        dt = time - self.time
        cov = self.covariance
        position_cov = (cov[:2, :2] + dt * (cov[:2, 2:] + cov[2:, :2]) + dt ** 2 * cov[2:, 2:]
                        + self.acceleration_psd * dt ** 3 / 3.0 * _EYE2)
        return self.extrapolate(time)[:2], position_cov

    def predict_to(self, time: float) -> None:
        dt = time - self.time
        if dt < 0:
            raise ValueError(f"Kalman filter: cannot predict backwards from t={self.time} to t={time}")
        model = self._models.get(dt)
        if model is None:    # frames come at a fixed period: F and Q once per period (and per rounding of
            # t_k - t_(k-1), a few values: each differs from the period in its last bits)
            model = self._models[dt] = (self.transition(dt), self.process_noise(dt))
        transition, noise = model
        self.mean = transition @ self.mean
        self.covariance = transition @ self.covariance @ transition.T + noise
        self.time = float(time)

    def update(self, position: np.ndarray) -> None:
        """Fuse a measured position (2,) taken at `self.time`."""
        innovation = np.asarray(position, dtype=np.float64) - self.mean[:2]
        innovation_cov = self.covariance[:2, :2] + self._measurement_cov
        gain = np.linalg.solve(innovation_cov, self.covariance[:2, :]).T     # (4, 2)
        self.mean = self.mean + gain @ innovation
        self.covariance = self.covariance - gain @ self.covariance[:2, :]
        self.covariance = 0.5 * (self.covariance + self.covariance.T)


@dataclass(frozen=True)
class PerceptionConfig:
    """The camera pipeline's parameters.

    mode: `rendered` or `projected` (module docstring). width, height: image size, px (even).
    frame_every: control steps per camera frame (frame rate = 1 / (frame_every Ts)).
    latency_steps: control steps from capture to the estimate using it. noise_px: std of the
    Gaussian noise on the detected centroid, px. quantisation_px: the std the filter assumes
    for the centroid's quantisation error, px (measured for the default ball and image:
    tests/test_perception.py). acceleration_psd: the filter's process noise, m^2/s^3.
    """

    mode: Mode = "rendered"
    width: int = 128
    height: int = 96
    frame_every: int = 1
    latency_steps: int = 1
    noise_px: float = 0.2
    quantisation_px: float = 0.2
    acceleration_psd: float = 0.05
    camera: str = "overhead"

    def __post_init__(self):
        if self.mode not in MODES:
            raise ValueError(f"perception mode {self.mode!r} not in {list(MODES)}")
        if self.width <= 0 or self.height <= 0 or self.width % 2 or self.height % 2:
            raise ValueError(f"camera image size must be positive and even, got {self.width}x{self.height}")
        if self.frame_every < 1:
            raise ValueError(f"frame_every must be >= 1 control step, got {self.frame_every}")
        if self.latency_steps < 0:
            raise ValueError(f"latency_steps must be >= 0, got {self.latency_steps}")
        if self.noise_px < 0 or self.quantisation_px < 0 or self.noise_px + self.quantisation_px == 0:
            raise ValueError(f"noise_px and quantisation_px must be >= 0 and not both 0, got "
                             f"{self.noise_px}, {self.quantisation_px}")


@dataclass(frozen=True)
class Frame:
    """One camera frame: control step of capture, the measured centroid (px, noise included;
    None when the ball was not seen), the pixel count, and the positions at capture (qpos)."""

    step: int
    centroid: np.ndarray | None
    pixels: int
    qpos: np.ndarray


class BallPerception:
    """The camera pipeline of the module docstring, for one ball (geom `ball_geom`).

    Call `reset(physics, prior_mean, prior_std, random)` at the start of an episode (it captures
    frame 0) and `advance(physics, random)` after every control step; `estimate()` is the ball
    state (x, y, vx, vy) at the current control step. `random` is the task's generator
    (numpy RandomState or Generator) for the pixel noise.
    """

    def __init__(self, physics, config: PerceptionConfig, control_timestep: float, ball_geom: str = "ball",
                 rule: ColourRule = ColourRule()):
        self.config = config
        self.control_timestep = float(control_timestep)
        self.rule = rule
        self._model = physics.model.ptr
        self.ball_geom = self._model.geom(ball_geom).id
        self.ball_body = int(self._model.geom_bodyid[self.ball_geom])
        self.ball_radius = float(self._model.geom_size[self.ball_geom, 0])
        self.camera: PinholeCamera | None = None
        self.filter: ConstantVelocityKalman | None = None
        self._renderer: FrameRenderer | None = None
        self._pending: deque[Frame] = deque()
        self.step = 0
        self.last_frame: Frame | None = None
        self._sensing: np.ndarray | None = None       # (ngeom,) bool, `sensing_geoms` at the first reset
        self._options: tuple[mujoco.MjvOption, mujoco.MjvOption] | None = None   # sensing, picture
        self._groups: np.ndarray | None = None        # the render model's geom groups, none culled
        self._fixed: np.ndarray | None = None         # ids of the geoms a window may cull, fixed to the world
        self._moving: np.ndarray | None = None        # and on moving bodies
        self._culled_in_order: np.ndarray | None = None   # both, in the order of their image boxes
        self._corners: np.ndarray | None = None       # the fixed ones' bounding boxes' corners (`box_corners`)
        self._fixed_boxes: np.ndarray | None = None   # the fixed ones' image boxes (this episode's camera)
        self._metres_per_pixel = 1.0                  # on the ball's plane at the image centre (set at reset)

    # --- the episode ------------------------------------------------------------------------
    def reset(self, physics, prior_mean: np.ndarray, prior_std: np.ndarray, random) -> None:
        """Start an episode: camera pose from `physics` (after forward), filter at its prior, frame 0."""
        cfg = self.config
        self.camera = PinholeCamera.of(physics.model, physics.data, cfg.camera, cfg.width, cfg.height)
        pixel_std = math.hypot(cfg.noise_px, cfg.quantisation_px)
        if self.filter is None:
            self.filter = ConstantVelocityKalman(cfg.acceleration_psd,
                                                 pixel_std * self.camera.metres_per_pixel(self.ball_radius))
        self.filter.reset(prior_mean, prior_std, 0.0)
        if self._sensing is None:
            self._sensing = sensing_geoms(physics, self.ball_geom, self.camera)
        self._metres_per_pixel = self.camera.metres_per_pixel(self.ball_radius)
        self._fixed_boxes = None
        self._pending.clear()
        self.step = 0
        self.last_frame = None
        self._capture(physics, random)
        self._release()

    def advance(self, physics, random) -> None:
        """One control step has passed: capture a frame if one is due, fuse what has arrived."""
        self.step += 1
        if self.step % self.config.frame_every == 0:
            self._capture(physics, random)
        self._release()

    def estimate(self) -> np.ndarray:
        """The ball state (x, y, vx, vy), m and m/s, at the current control step."""
        return self.filter.extrapolate(self.step * self.control_timestep)

    def ball_position(self, physics) -> np.ndarray:
        """The ball centre's true world position (3,), m."""
        return physics.data.ptr.xpos[self.ball_body].copy()

    # --- measurement ------------------------------------------------------------------------
    def render(self, data) -> np.ndarray:
        """The sensing image (H, W, 3) uint8 of `data` (positions as last computed): the whole
        frame with only the sensing geoms (`sensing_geoms`) drawn, as segmentation sees it."""
        renderer = self._frame_renderer()
        renderer.model.geom_group[:] = self._groups
        return renderer.render(data, option=self._options[0])

    def picture(self, data) -> np.ndarray:
        """The camera's whole frame (H, W, 3) uint8 of the whole scene (every geom) of `data`."""
        return self._frame_renderer().render(data, option=self._options[1])

    def _frame_renderer(self) -> FrameRenderer:
        """The sensing camera's renderer, made on first use from a copy of the model without
        anti-aliasing, shadows or reflections and with an off-screen buffer of the image's size
        (on the software renderer that cuts a 128 x 96 frame from ~50 ms to ~2-5 ms; without
        anti-aliasing a pixel is the ball's or not). What segmentation need not see goes to
        geom group HIDDEN_GROUP, which the sensing option leaves out and the picture option
        draws: the geoms that cannot be in front of the ball (`sensing_geoms`: the table and
        the floor, most of a frame's rendering), and those outside the tracking window. The
        skybox is not drawn (the floor fills the camera's view; drawing it cost ~80 us a frame).
        Pipelines of one compiled model (a vector env's copies) share the renderer
        (`shared_renderer`); each sets the geom groups it renders with."""
        if self._renderer is None:
            sensing, picture = mujoco.MjvOption(), mujoco.MjvOption()
            drawn = picture.geomgroup[np.clip(self._model.geom_group, 0, mujoco.mjNGROUP - 1)].astype(bool)
            cullable = np.flatnonzero(self._sensing & drawn)    # sensing geoms a window may leave out
            moving = self._model.body_weldid[self._model.geom_bodyid[cullable]] != 0
            self._fixed, self._moving = cullable[~moving], cullable[moving]
            self._culled_in_order = np.concatenate([self._fixed, self._moving])
            self._corners = box_corners(self._model, self._fixed)
            self._groups = self._model.geom_group.copy()
            self._groups[~self._sensing & drawn] = HIDDEN_GROUP
            sensing.geomgroup[HIDDEN_GROUP], picture.geomgroup[HIDDEN_GROUP] = 0, 1
            self._options = (sensing, picture)
            self._renderer = shared_renderer(self._model, self.config)
        return self._renderer

    def measure(self, physics) -> tuple[np.ndarray | None, int]:
        """The ball's centroid (px, before noise) and pixel count in the current frame, by the
        configured mode. Rendered: the sensing geoms in the tracking window (`window`) are
        segmented; when the ball is not in it, or its pixels reach a side of the window inside
        the frame (so some may lie outside), the whole frame is (the same pixels as a whole
        frame's segmentation, either way)."""
        if self.config.mode != "rendered":
            return self.camera.sphere_silhouette_centroid(self.ball_position(physics), self.ball_radius)
        window = self.window()
        if window is not None:
            centroid, pixels, clipped = self._segment(physics.data, window)
            if pixels and not clipped:
                return centroid, pixels
        return self._segment(physics.data, None)[:2]

    def window(self) -> tuple[int, int, int, int] | None:
        """The tracking window (left, top, width, height), px: the ball's image where the filter
        predicts it for the current step, widened by WINDOW_SIGMAS predicted position stds and
        WINDOW_MARGIN_PX; None where that is not a proper part of the frame (the prior at an
        episode's first frame, a ball predicted out of the image)."""
        cfg, camera = self.config, self.camera
        mean, covariance = self.filter.predicted_position(self.step * self.control_timestep)
        (x, y, depth), = camera.to_camera(np.array([[mean[0], mean[1], self.ball_radius]]))
        depth = -depth
        if not depth > self.ball_radius:
            return None
        u, v = cfg.width / 2.0 + camera.focal * x / depth, cfg.height / 2.0 - camera.focal * y / depth
        (a, b), (_, d) = covariance
        largest_variance = 0.5 * (a + d) + math.hypot(0.5 * (a - d), b)      # of the 2 x 2 covariance
        spread = math.sqrt(max(largest_variance, 0.0)) / self._metres_per_pixel
        reach = camera.focal * self.ball_radius / (depth - self.ball_radius) + WINDOW_SIGMAS * spread + WINDOW_MARGIN_PX
        if not math.isfinite(reach):
            return None
        left, top = max(int(math.floor(u - reach)), 0), max(int(math.floor(v - reach)), 0)
        right, bottom = min(int(math.ceil(u + reach)), cfg.width), min(int(math.ceil(v + reach)), cfg.height)
        if right <= left or bottom <= top or (right - left) * (bottom - top) >= cfg.width * cfg.height:
            return None
        return left, top, right - left, bottom - top

    def _segment(self, data, window) -> tuple[np.ndarray | None, int, bool]:
        """Centroid (frame px) and count of the ball-coloured pixels of the sensing geoms in
        `window` (None: the whole frame), and whether they reach a side of the window that lies
        inside the frame."""
        renderer = self._frame_renderer()
        groups = self._groups
        if window is not None:
            if self._fixed_boxes is None:     # fixed geoms and camera: their image boxes once an episode
                self._fixed_boxes = image_boxes(data.ptr, self._fixed, self._corners, self.camera)
            # the moving ones by their bounding spheres, every frame
            seen = np.concatenate([boxes_meet(self._fixed_boxes, window),
                                   spheres_meet(data.ptr.geom_xpos[self._moving], self._model.geom_rbound[self._moving],
                                                self.camera, window)])
            groups = groups.copy()
            groups[self._culled_in_order[~seen]] = HIDDEN_GROUP
        renderer.model.geom_group[:] = groups
        image = renderer.render(data, region=window, option=self._options[0])
        mask = self.rule.mask(image)
        if window is None:
            return (*mask_centroid(mask), False)
        left, top, width, height = window
        centroid, pixels = mask_centroid(mask, left, top)
        if not pixels:
            return centroid, pixels, False
        clipped = ((left > 0 and mask[:, 0].any()) or (top > 0 and mask[0].any())
                   or (left + width < self.config.width and mask[:, -1].any())
                   or (top + height < self.config.height and mask[-1].any()))
        return centroid, pixels, bool(clipped)

    def _capture(self, physics, random) -> None:
        centroid, pixels = self.measure(physics)
        noise = random.normal(0.0, 1.0, size=2) * self.config.noise_px   # drawn even when unseen
        frame = Frame(self.step, None if centroid is None else centroid + noise, pixels,
                      physics.data.ptr.qpos.copy())
        self.last_frame = frame
        self._pending.append(frame)

    def _release(self) -> None:
        while self._pending and self._pending[0].step + self.config.latency_steps <= self.step:
            frame = self._pending.popleft()
            if frame.centroid is None:
                continue
            point = self.camera.pixel_to_plane(frame.centroid[None], self.ball_radius)[0]
            self.filter.predict_to(frame.step * self.control_timestep)
            self.filter.update(point[:2])

    # --- pictures -----------------------------------------------------------------------------
    def annotated_image(self) -> np.ndarray:
        """The last frame's picture (the whole scene at its positions) with the detection
        (magenta cross) and the current estimate (cyan ring) drawn on it."""
        frame = self.last_frame
        image = next(self._frame_renderer().render_qpos(frame.qpos[None], option=self._options[1]))
        if frame.centroid is not None:
            draw_cross(image, frame.centroid, (255, 0, 255))
        estimate = np.array([*self.estimate()[:2], self.ball_radius])
        draw_ring(image, self.camera.project(estimate[None])[0], (0, 255, 255))
        return image

    def close(self) -> None:
        """Lets go of the renderer (closed when no pipeline holds it)."""
        self._renderer = None


_RENDERERS: weakref.WeakValueDictionary = weakref.WeakValueDictionary()   # see shared_renderer


def shared_renderer(model: mujoco.MjModel, config: PerceptionConfig) -> FrameRenderer:
    """The sensing camera's renderer of `model` (a compiled model) for `config`'s image, one
    per model and image while any pipeline holds it: a copy of the model without anti-aliasing,
    shadows or reflections, an off-screen buffer of the image's size, no skybox. It keeps the
    model alive, so the model's id names it."""
    key = (id(model), config.width, config.height, config.camera)
    renderer = _RENDERERS.get(key)
    if renderer is None:
        copied = copy.copy(model)
        copied.vis.quality.offsamples = 0
        copied.light_castshadow[:] = 0
        copied.mat_reflectance[:] = 0.0
        copied.vis.global_.offwidth, copied.vis.global_.offheight = config.width, config.height
        renderer = FrameRenderer(copied, config.width, config.height, config.camera, skybox=False)
        renderer.source_model = model    # pins the id in the key
        _RENDERERS[key] = renderer
    return renderer


def _plot(image: np.ndarray, rows: np.ndarray, cols: np.ndarray, colour) -> None:
    keep = (rows >= 0) & (rows < image.shape[0]) & (cols >= 0) & (cols < image.shape[1])
    image[rows[keep], cols[keep]] = colour


def draw_cross(image: np.ndarray, centre: np.ndarray, colour, arm: int = 3) -> None:
    """A '+' of half-length `arm` px at pixel coordinates `centre` (in place)."""
    col, row = int(math.floor(centre[0])), int(math.floor(centre[1]))
    offsets = np.arange(-arm, arm + 1)
    _plot(image, np.full(offsets.size, row), col + offsets, colour)
    _plot(image, row + offsets, np.full(offsets.size, col), colour)


def draw_ring(image: np.ndarray, centre: np.ndarray, colour, radius: float = 4.0) -> None:
    """A one-pixel circle of `radius` px around pixel coordinates `centre` (in place)."""
    angles = np.linspace(0.0, 2.0 * np.pi, 48, endpoint=False)
    cols = np.floor(centre[0] + radius * np.cos(angles)).astype(int)
    rows = np.floor(centre[1] + radius * np.sin(angles)).astype(int)
    _plot(image, rows, cols, colour)
