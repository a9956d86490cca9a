"""The drawing of ``flexarm/PressTrack-v0`` (``render_mode="rgb_array"``): the arm
with its bent link 2, the circle, the reference point and the contact force,
rasterised with NumPy alone (no OpenGL, no display, no imaging library).

Every primitive is a signed-distance test over the pixels of its bounding box:
a pixel is painted when its centre lies within half the line width of the
segment (or ring), so lines are solid and the picture is the same on every
machine.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:
    from .press_track import PressTrackTask

_Image = npt.NDArray[np.uint8]

BACKGROUND = (255, 255, 255)
SURFACE = (150, 150, 150)
LINK1 = (40, 70, 160)
LINK2 = (60, 140, 220)
JOINT = (20, 20, 20)
REFERENCE = (30, 160, 60)
FORCE = (210, 40, 40)
FORCE_DESIRED = (250, 170, 170)

#: Metres of arrow per newton of normal force.
ARROW_M_PER_N = 0.1


class Canvas:
    """An RGB image of ``size`` x ``size`` pixels showing the square of half-width
    ``half`` (m) about joint 1, +Y up."""

    def __init__(self, size: int, half: float) -> None:
        if size < 16:
            raise ValueError(f"render_size must be at least 16 pixels, got {size}")
        self.size = size
        self.scale = size / (2.0 * half)
        self.half = half
        self.image: _Image = np.empty((size, size, 3), np.uint8)
        self.image[:] = BACKGROUND

    def pixel(self, p: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Pixel coordinates (column, row) of the point ``p`` (m)."""
        x, y = np.asarray(p, dtype=np.float64)
        return np.array([(x + self.half) * self.scale, (self.half - y) * self.scale])

    def _box(self, lo: npt.NDArray[np.float64], hi: npt.NDArray[np.float64]) -> tuple[slice, slice, Any, Any] | None:
        c0, r0 = np.maximum(np.floor(lo).astype(int), 0)
        c1, r1 = np.minimum(np.ceil(hi).astype(int) + 1, self.size)
        if c0 >= c1 or r0 >= r1:
            return None
        cols, rows = np.meshgrid(np.arange(c0, c1) + 0.5, np.arange(r0, r1) + 0.5)
        return slice(r0, r1), slice(c0, c1), cols, rows

    def segment(self, a: npt.ArrayLike, b: npt.ArrayLike, width: float, color: tuple[int, int, int]) -> None:
        """A line from ``a`` to ``b`` (m), ``width`` pixels wide."""
        pa, pb = self.pixel(a), self.pixel(b)
        w = width / 2.0
        box = self._box(np.minimum(pa, pb) - w, np.maximum(pa, pb) + w)
        if box is None:
            return
        rs, cs, cols, rows = box
        d = pb - pa
        length2 = float(d @ d)
        u = ((cols - pa[0]) * d[0] + (rows - pa[1]) * d[1]) / length2 if length2 > 0 else np.zeros_like(cols)
        u = np.clip(u, 0.0, 1.0)
        dist = np.hypot(cols - (pa[0] + u * d[0]), rows - (pa[1] + u * d[1]))
        view = self.image[rs, cs]
        view[dist <= w] = color

    def polyline(self, points: npt.ArrayLike, width: float, color: tuple[int, int, int]) -> None:
        pts = np.asarray(points, dtype=np.float64)
        for a, b in zip(pts[:-1], pts[1:]):
            self.segment(a, b, width, color)

    def disc(self, c: npt.ArrayLike, radius_px: float, color: tuple[int, int, int]) -> None:
        """A filled disc of ``radius_px`` pixels about ``c`` (m)."""
        pc = self.pixel(c)
        box = self._box(pc - radius_px, pc + radius_px)
        if box is None:
            return
        rs, cs, cols, rows = box
        view = self.image[rs, cs]
        view[np.hypot(cols - pc[0], rows - pc[1]) <= radius_px] = color

    def ring(self, radius: float, width: float, color: tuple[int, int, int]) -> None:
        """The circle of ``radius`` (m) about joint 1, ``width`` pixels wide."""
        pc = self.pixel((0.0, 0.0))
        rp = radius * self.scale
        box = self._box(pc - rp - width, pc + rp + width)
        if box is None:
            return
        rs, cs, cols, rows = box
        view = self.image[rs, cs]
        view[np.abs(np.hypot(cols - pc[0], rows - pc[1]) - rp) <= width / 2.0] = color


def arm_points(a: npt.NDArray[np.float64], task: PressTrackTask) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Joint 2 and the bent link 2's points (m, base frame) at coordinates ``a``:
    ``p(x) = elbow + x e12 + delta(x) n12`` with ``delta(x) = sum_j phi_j(x) q_j``
    (paper eq. 12 along the link)."""
    th1, th2, q = a[0], a[1], a[2:]
    elbow = task.l1 * np.array([np.cos(th1), np.sin(th1)])
    th12 = th1 + th2
    e = np.array([np.cos(th12), np.sin(th12)])
    n = np.array([-np.sin(th12), np.cos(th12)])
    delta = q @ task.shapes if len(q) else np.zeros_like(task.shape_x)
    points = elbow + np.outer(task.shape_x, e) + np.outer(delta, n)
    return elbow, points


def draw_frame(state: dict[str, Any], task: PressTrackTask, size: int) -> _Image:
    """The frame of a slot's ``render_state``: the circle (grey), the reference
    point on it (green), link 1 (dark blue), the bent link 2 (light blue), the
    joints (black), and at the tip the normal force (red) beside the set force
    (pale red), ``ARROW_M_PER_N`` m per N, pointing into the surface."""
    # The square that holds the circle of the largest radius and the arm on it
    # (every point of the arm is within max(l1, tip radius) of joint 1).
    half = 1.1 * max(task.l1, task.radius_range[1] + task.initial_gap_range[1])
    canvas = Canvas(size, half)
    lw = max(1.0, size / 128.0)
    radius = float(state["surface_radius"])
    canvas.ring(radius, lw, SURFACE)
    phi = float(state["reference_angle"])
    canvas.disc(radius * np.array([np.cos(phi), np.sin(phi)]), 2.5 * lw, REFERENCE)
    a = np.asarray(state["a"], dtype=np.float64)
    elbow, link2 = arm_points(a, task)
    canvas.segment((0.0, 0.0), elbow, 3.0 * lw, LINK1)
    canvas.polyline(link2, 2.0 * lw, LINK2)
    tip = link2[-1]
    r = float(np.hypot(*tip))
    inward = -tip / r if r > 0 else np.array([-1.0, 0.0])
    # The forces the tip presses with, along the surface's inward normal.
    side = np.array([-inward[1], inward[0]]) * 2.0 * lw / canvas.scale
    canvas.segment(tip + side, tip + side + inward * ARROW_M_PER_N * float(state["force_desired"]), lw, FORCE_DESIRED)
    if state["normal_force"] > 0:
        length = min(ARROW_M_PER_N * float(state["normal_force"]), half)
        canvas.segment(tip, tip + inward * length, 1.5 * lw, FORCE)
    canvas.disc((0.0, 0.0), 2.5 * lw, JOINT)
    canvas.disc(elbow, 2.0 * lw, JOINT)
    canvas.disc(tip, 1.5 * lw, LINK2)
    return canvas.image
