"""The guiding robot's head camera: a 128 x 32 RGB image ray-cast through the 2D world.

One ray per column (a pinhole with square pixels, so f = (W/2) / tan(fov/2)). Along each ray
the nearest arena wall, cage face and guided-robot face are found analytically; each becomes a
vertical strip whose rows follow from its depth z and height in perspective,
v = horizon_row + f (camera height - height) / z, and a depth buffer decides what is in front.
Faces are shaded by their normal against a fixed light, so the cage's corners show as vertical
edges. The guided robot's top face shows because the camera looks down on it; its LEDs are
small spheres drawn as discs, hidden by walls in front. The guiding robot's own body is not
drawn (the head sits ahead of it and looks away from it). Pixel (i, j) spans [j, j+1) x
[i, i+1) in continuous image coordinates.
"""
from __future__ import annotations

import math

import numpy as np

from mlrl_cli.envs.guiding.config import GuidingTask
from numba import njit

from mlrl_cli.envs.guiding.geometry import ray_hit
from mlrl_cli.envs.guiding.world import Pose, arena_faces, cage_faces

# Labels of the ground-truth label image (`render(..., labels=True)`), for tests and drawing.
BACKGROUND, WALL, CAGE, BODY, LED_FRONT, LED_BACK = range(6)


def focal_length(task: GuidingTask) -> float:
    """f [px]: half the image width over tan(fov / 2)."""
    return task.camera.width / 2 / math.tan(task.camera.fov / 2)


def _shade(ambient: float, light: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """Lambert shading of faces with unit normals [S, 2] (toward their visible side)."""
    return ambient + (1 - ambient) * np.clip(normals @ light, 0.0, 1.0)


def _normals(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Right-hand normals of segments a -> b (outward for a counter-clockwise outline)."""
    e = b - a
    n = np.stack([e[:, 1], -e[:, 0]], axis=1)
    return n / np.linalg.norm(n, axis=1, keepdims=True)


@njit(cache=True)
def _raster(img, lab, depth, px, py, fx, fy, tan, static_a, static_b, n_walls, wall_rgb, cage_rgb,
            gx, gy, ga, half_l, half_w, body_rgb, light_x, light_y, ambient, sky_rgb, floor_rgb,
            f, v0, cam_h, wall_h, cage_h, body_h, leds, led_rgb):
    """Fill img [H, W, 3], lab [H, W] and depth [H, W] (nearest wall or cage) in place."""
    H, W = img.shape[0], img.shape[1]
    c, s = np.cos(ga), np.sin(ga)
    corners = np.empty((4, 2))
    for k, (u, v) in enumerate(((half_l, half_w), (-half_l, half_w), (-half_l, -half_w), (half_l, -half_w))):
        corners[k, 0] = gx + c * u - s * v
        corners[k, 1] = gy + s * u + c * v
    shade = np.empty(4)
    for k in range(4):   # counter-clockwise corners: right-hand normals point out
        ex = corners[(k + 1) % 4, 0] - corners[k, 0]
        ey = corners[(k + 1) % 4, 1] - corners[k, 1]
        n = np.hypot(ex, ey)
        shade[k] = ambient + (1 - ambient) * min(max((ey * light_x - ex * light_y) / n, 0.0), 1.0)
    for j in range(W):
        dx, dy = fx - tan[j] * fy, fy + tan[j] * fx      # forward + tan * left: t is depth z
        zw, iw, zc, ic = np.inf, 0, np.inf, 0
        for k in range(static_a.shape[0]):
            t = ray_hit(px, py, dx, dy, static_a[k, 0], static_a[k, 1], static_b[k, 0], static_b[k, 1])
            if k < n_walls:
                if t < zw:
                    zw, iw = t, k
            elif t < zc:
                zc, ic = t, k - n_walls
        z_in, z_out, ir = np.inf, -np.inf, 0
        for k in range(4):
            t = ray_hit(px, py, dx, dy, corners[k, 0], corners[k, 1],
                        corners[(k + 1) % 4, 0], corners[(k + 1) % 4, 1])
            if t < np.inf:
                if t < z_in:
                    z_in, ir = t, k
                z_out = max(z_out, t)
        top_w, bot_w = v0 + f * (cam_h - wall_h) / zw, v0 + f * cam_h / zw
        top_c, bot_c = v0 + f * (cam_h - cage_h) / zc, v0 + f * cam_h / zc
        top_r, bot_r = v0 + f * (cam_h - body_h) / z_in, v0 + f * cam_h / z_in
        top_far = v0 + f * (cam_h - body_h) / z_out if z_out > 0 else np.inf
        for i in range(H):
            pc = i + 0.5
            z, label = np.inf, 0
            for ch in range(3):
                img[i, j, ch] = sky_rgb[ch] if pc < v0 else floor_rgb[ch]
            if top_w <= pc < bot_w:
                z, label = zw, 1
                for ch in range(3):
                    img[i, j, ch] = wall_rgb[iw, ch]
            if top_c <= pc < bot_c and zc < z:
                z, label = zc, 2
                for ch in range(3):
                    img[i, j, ch] = cage_rgb[ic, ch]
            depth[i, j] = z
            if top_far <= pc < bot_r and z_in <= z:
                label = 3
                k = shade[ir] if pc >= top_r else 1.0   # the roof faces the sky
                for ch in range(3):
                    img[i, j, ch] = np.uint8(body_rgb[ch] * k)
            lab[i, j] = label
    for e in range(leds.shape[0]):          # farther LED first, so the nearer covers it
        z, u, v, rad = leds[e, 0], leds[e, 1], leds[e, 2], leds[e, 3]
        if not z > 0:
            continue
        for i in range(max(int(v - rad), 0), min(int(v + rad) + 1, H)):
            for j in range(max(int(u - rad), 0), min(int(u + rad) + 1, W)):
                if (j + 0.5 - u) ** 2 + (i + 0.5 - v) ** 2 <= rad * rad and z < depth[i, j]:
                    for ch in range(3):
                        img[i, j, ch] = led_rgb[int(leds[e, 4]), ch]
                    lab[i, j] = 4 + int(leds[e, 4])


class CameraModel:
    """The camera of one task: precomputes the rays in the camera frame and the static faces'
    shaded colours; `render` draws one image."""

    def __init__(self, task: GuidingTask):
        self.task = task
        cam, pal = task.camera, task.palette
        self.W, self.H = cam.width, cam.image_height
        self.f = focal_length(task)
        self.tan = (self.W / 2 - (np.arange(self.W) + 0.5)) / self.f      # left of the axis > 0
        self.light = np.array([math.cos(cam.light_angle), math.sin(cam.light_angle)])
        walls, cage = arena_faces(task), cage_faces(task)
        # the arena outline runs counter-clockwise around the inside: inward = left-hand normals
        self.wall_rgb = _rgb(np.outer(_shade(cam.ambient, self.light, -_normals(walls.a, walls.b)), pal.wall))
        # the cage's U runs counter-clockwise around its walls, so right-hand normals point out
        self.cage_rgb = _rgb(np.outer(_shade(cam.ambient, self.light, _normals(cage.a, cage.b)), pal.cage))
        self.static_a = np.ascontiguousarray(np.concatenate([walls.a, cage.a]))
        self.static_b = np.ascontiguousarray(np.concatenate([walls.b, cage.b]))
        self.n_walls = len(walls.a)
        self._body = np.asarray(pal.guided_body, dtype=float)
        self._sky, self._floor = _rgb(pal.sky), _rgb(pal.floor)
        self._led_rgb = _rgb([pal.led_front, pal.led_back])

    def project(self, cam_x: float, cam_y: float, yaw: float, x: float, y: float, height: float):
        """Image position (u, v) [px, continuous] and depth z [m] of a world point; z <= 0
        behind the camera."""
        cam = self.task.camera
        qx, qy = x - cam_x, y - cam_y
        z = qx * math.cos(yaw) + qy * math.sin(yaw)
        lat = -qx * math.sin(yaw) + qy * math.cos(yaw)
        if z <= 0:
            return math.nan, math.nan, z
        return self.W / 2 - self.f * lat / z, cam.horizon_row + self.f * (cam.height - height) / z, z

    def render(self, cam_x: float, cam_y: float, yaw: float, guided: Pose, labels: bool = False):
        """The image [H, W, 3] uint8 (RGB) seen from (cam_x, cam_y) looking along `yaw`; with
        labels=True also the label image [H, W] (BACKGROUND ... LED_BACK)."""
        task, cam = self.task, self.task.camera
        leds = np.zeros((2, 5))
        for e, sign in enumerate((1.0, -1.0)):
            lx = guided.x + sign * task.leds.offset * math.cos(guided.angle)
            ly = guided.y + sign * task.leds.offset * math.sin(guided.angle)
            u, v, z = self.project(cam_x, cam_y, yaw, lx, ly, task.leds.height)
            # at least half a pixel's diagonal, so that a far LED still lights a pixel
            rad = max(self.f * task.leds.radius / z, math.sqrt(0.5)) if z > task.leds.radius else 0.0
            leds[e] = (z if z > task.leds.radius else -1.0, u, v, rad, e)
        if leds[1, 0] < leds[0, 0]:
            leds = leds[::-1].copy()
        img = np.empty((self.H, self.W, 3), dtype=np.uint8)
        lab = np.empty((self.H, self.W), dtype=np.int8)
        depth = np.empty((self.H, self.W))
        r = task.robot
        _raster(img, lab, depth, cam_x, cam_y, math.cos(yaw), math.sin(yaw), self.tan,
                self.static_a, self.static_b, self.n_walls, self.wall_rgb, self.cage_rgb,
                guided.x, guided.y, guided.angle, r.length / 2, r.width / 2, self._body,
                self.light[0], self.light[1], cam.ambient, self._sky, self._floor,
                self.f, cam.horizon_row, cam.height, task.arena.wall_height,
                task.arena.cage_wall_height, r.height, leds, self._led_rgb)
        return (img, lab) if labels else img


def _rgb(values) -> np.ndarray:
    return np.ascontiguousarray(np.clip(np.rint(np.asarray(values, dtype=float)), 0, 255).astype(np.uint8))
