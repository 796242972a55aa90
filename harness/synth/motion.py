"""Camera trajectories: a smooth path in the world plus an orientation profile, as continuous functions of time.

World frame: ENU-like, x east, y north, z up, metres, origin on the ground at the start of the path (the GPS
origin). Camera frame: x right, y down, z forward. :meth:`CameraMotion.poses_world_from_cam` gives 4x4
world-from-camera matrices at any times (used for ground truth and, at sub-frame times, for motion blur).

Profiles:
- ``trail``: a ground robot on a winding trail, ~1 m/s, camera at 0.75 m, pitch -10 deg, roll and pitch within
  about 1 deg, slow look-around yaw of a few degrees; the optional return leg is a tight U-turn then the same trail
  back, 1.2 m to the side.
- ``drone``: a figure-of-eight flight (the path crosses itself: revisits) at about 2.2 m with height changes,
  look-around yaw of +-20 deg on top of the path heading, banking roll up to ~15 deg and pitch swings of +-5 deg;
  the return leg flies the same path backwards.
- ``survey``: a slow nadir survey flight (the downward-looking camera SVO was designed for): a gently meandering
  path, the optical axis straight down (tilt within ~2 deg), the image top pointing along the path heading, yaw
  wobble of +-3 deg, height ``height_m`` +-1.2 m with slow changes (under 0.5 m/s), always within 2-10 m; the
  optional return leg is a slow U-turn of radius 1 m and the same path back 2 m to the side (footprints overlap).
- ``sideways``: a hand-held camera carried slowly along a gently meandering path while it looks to the right, at
  the trunks and undergrowth a few metres away (the lateral motion in front of nearby structure of LSD-SLAM's own
  example sequences): height 1.5 m, pitch -12 deg, a walker's bob of about 1.5 cm and rotation wobble of 1-2 deg.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from harness.synth.presets import SynthParams

DS = 0.01  # path sampling, metres
SURVEY_HEIGHT_RANGE_M = (2.0, 10.0)  # the survey camera never leaves this band above the ground


def rotation_world_from_cam(yaw: np.ndarray, pitch: np.ndarray, roll: np.ndarray) -> np.ndarray:
    """(N,3,3) world-from-camera rotations; yaw from +x (east) counter-clockwise, pitch up, roll right-wing-down."""
    cy, sy = np.cos(yaw), np.sin(yaw)
    cp, sp = np.cos(pitch), np.sin(pitch)
    fwd = np.stack([cy * cp, sy * cp, sp], axis=-1)
    right0 = np.stack([sy, -cy, np.zeros_like(yaw)], axis=-1)
    down0 = np.cross(fwd, right0)
    cr, sr = np.cos(roll)[..., None], np.sin(roll)[..., None]
    right = cr * right0 + sr * down0
    down = -sr * right0 + cr * down0
    return np.stack([right, down, fwd], axis=-1)


@dataclass
class CameraMotion:
    """A sampled path (arc length ``s_m``, positions ``xy`` and base height) and its time table."""

    profile: str
    s_m: np.ndarray  # (K,) arc length
    xy: np.ndarray  # (K,2)
    heading: np.ndarray  # (K,) unwrapped path heading, rad
    curvature: np.ndarray  # (K,) signed curvature, 1/m
    t_s: np.ndarray  # (K,) time at which each sample is reached
    height_m: float
    phases: np.ndarray  # random phases of the orientation wobble

    @property
    def duration_s(self) -> float:
        return float(self.t_s[-1])

    def path_xy(self, step_m: float = 0.1) -> np.ndarray:
        """(M,2) path points every ``step_m`` metres (for clearing trees off the path)."""
        k = max(1, int(round(step_m / DS)))
        return self.xy[::k]

    def poses_world_from_cam(self, times_s: np.ndarray) -> np.ndarray:
        """(N,4,4) world-from-camera poses at ``times_s`` (clamped to the path ends)."""
        t = np.atleast_1d(np.asarray(times_s, dtype=np.float64))
        s = np.interp(t, self.t_s, self.s_m)
        x = np.interp(s, self.s_m, self.xy[:, 0])
        y = np.interp(s, self.s_m, self.xy[:, 1])
        head = np.interp(s, self.s_m, self.heading)
        kappa = np.interp(s, self.s_m, self.curvature)
        ph = self.phases
        if self.profile == "trail":
            z = (self.height_m + 0.008 * np.sin(2 * np.pi * 1.7 * t + ph[0])
                 + 0.004 * np.sin(2 * np.pi * 3.1 * t + ph[1]))
            yaw = head + np.radians(3.0) * np.sin(2 * np.pi * t / 7.0 + ph[2]) + np.radians(1.0) * np.sin(
                2 * np.pi * t / 2.3 + ph[3])
            pitch = np.radians(-10.0) + np.radians(0.8) * np.sin(2 * np.pi * 1.3 * t + ph[4])
            roll = np.radians(0.8) * np.sin(2 * np.pi * 0.9 * t + ph[5])
        elif self.profile == "sideways":
            z = (self.height_m + 0.015 * np.sin(2 * np.pi * 1.6 * t + ph[0])
                 + 0.006 * np.sin(2 * np.pi * 2.9 * t + ph[1]))
            yaw = head - np.pi / 2 + np.radians(2.0) * np.sin(2 * np.pi * t / 6.0 + ph[2]) + np.radians(0.8) * np.sin(
                2 * np.pi * t / 1.7 + ph[3])
            pitch = np.radians(-12.0) + np.radians(1.2) * np.sin(2 * np.pi * 1.1 * t + ph[4])
            roll = np.radians(1.5) * np.sin(2 * np.pi * 0.7 * t + ph[5])
        elif self.profile == "survey":
            z = self.height_m + 1.0 * np.sin(2 * np.pi * s / 17.0 + ph[0]) + 0.2 * np.sin(2 * np.pi * s / 6.1 + ph[1])
            z = np.clip(z, *SURVEY_HEIGHT_RANGE_M)
            yaw = head + np.radians(3.0) * np.sin(2 * np.pi * t / 9.0 + ph[2]) + np.radians(1.0) * np.sin(
                2 * np.pi * t / 3.1 + ph[3])
            pitch = np.radians(-90.0) + np.radians(1.5) * np.sin(2 * np.pi * t / 4.3 + ph[4])
            roll = np.radians(1.2) * np.sin(2 * np.pi * t / 3.7 + ph[5])
        else:
            z = self.height_m + 0.45 * np.sin(2 * np.pi * s / 9.0 + ph[0]) + 0.25 * np.sin(2 * np.pi * s / 4.3 + ph[1])
            yaw = head + np.radians(20.0) * np.sin(2 * np.pi * t / 6.0 + ph[2]) + np.radians(5.0) * np.sin(
                2 * np.pi * t / 1.9 + ph[3])
            pitch = np.radians(-5.0) + np.radians(5.0) * np.sin(2 * np.pi * t / 5.0 + ph[4])
            speed = np.gradient(self.s_m, self.t_s).mean()
            bank = np.clip(np.arctan(kappa * speed**2 / 9.81) * 1.5, np.radians(-15), np.radians(15))
            roll = bank + np.radians(3.0) * np.sin(2 * np.pi * 1.1 * t + ph[5])
        out = np.tile(np.eye(4), (len(t), 1, 1))
        out[:, :3, :3] = rotation_world_from_cam(yaw, pitch, roll)
        out[:, 0, 3], out[:, 1, 3], out[:, 2, 3] = x, y, z
        return out


def _integrate(heading: np.ndarray, start: np.ndarray) -> np.ndarray:
    steps = np.stack([np.cos(heading), np.sin(heading)], axis=1) * DS
    xy = np.concatenate([start[None], start[None] + np.cumsum(steps[:-1], axis=0)], axis=0)
    return xy


def _trail_path(length_m: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    s = np.arange(0.0, length_m + DS / 2, DS)
    psi0 = rng.uniform(0, 2 * np.pi)
    heading = np.full_like(s, psi0)
    for lam, amp in ((23.0, 0.3), (13.0, 0.2), (7.0, 0.1)):
        heading += amp * rng.uniform(0.6, 1.0) * np.sin(2 * np.pi * s / lam + rng.uniform(0, 2 * np.pi))
    return _integrate(heading, np.zeros(2)), heading


def _survey_path(length_m: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    s = np.arange(0.0, length_m + DS / 2, DS)
    heading = np.full_like(s, rng.uniform(0, 2 * np.pi))
    for lam, amp in ((31.0, 0.2), (11.0, 0.1)):
        heading += amp * rng.uniform(0.6, 1.0) * np.sin(2 * np.pi * s / lam + rng.uniform(0, 2 * np.pi))
    return _integrate(heading, np.zeros(2)), heading


def _drone_path(length_m: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    n_loops = max(1, int(round(length_m / 45.0)))
    u = np.linspace(0, 2 * np.pi * n_loops, 20000 * n_loops)
    b = rng.uniform(0.5, 0.7)
    pts = np.stack([np.sin(u), b * np.sin(2 * u)], axis=1)
    pts += 0.05 * np.stack([np.sin(3.3 * u + rng.uniform(0, 6)), np.sin(2.7 * u + rng.uniform(0, 6))], axis=1)
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    scale = length_m / seg.sum()
    pts = pts * scale
    rot = rng.uniform(0, 2 * np.pi)
    c, s_ = np.cos(rot), np.sin(rot)
    pts = pts @ np.array([[c, s_], [-s_, c]])
    cum = np.concatenate([[0.0], np.cumsum(seg * scale)])
    s = np.arange(0.0, length_m + DS / 2, DS)
    xy = np.stack([np.interp(s, cum, pts[:, 0]), np.interp(s, cum, pts[:, 1])], axis=1)
    d = np.gradient(xy, axis=0)
    heading = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
    return xy - xy[0], heading


def build_motion(params: SynthParams, rng: np.random.Generator) -> CameraMotion:
    """Sample the path for ``params.motion`` and time-parameterise it over the sequence duration."""
    m = params.motion
    if m.profile == "trail":
        xy, heading = _trail_path(m.length_m, rng)
    elif m.profile in ("survey", "sideways"):
        xy, heading = _survey_path(m.length_m, rng)
    else:
        xy, heading = _drone_path(m.length_m, rng)
    slow = np.ones(len(xy))  # relative speed along the path
    if m.return_leg:
        if m.profile in ("trail", "survey"):
            radius = 0.6 if m.profile == "trail" else 1.0
            n_turn = int(np.pi * radius / DS)
            turn_heading = heading[-1] + np.linspace(0, np.pi, n_turn + 1)[1:]
            turn_xy = _integrate(turn_heading, xy[-1] + DS * np.array([np.cos(heading[-1]), np.sin(heading[-1])]))
            back = xy[::-1]
            normal_left = np.stack([-np.sin(heading[::-1]), np.cos(heading[::-1])], axis=1)
            back_xy = back + 2 * radius * normal_left
            back_heading = heading[::-1] + np.pi
            xy = np.concatenate([xy, turn_xy, back_xy])
            heading = np.concatenate([heading, turn_heading, back_heading])
            slow = np.concatenate([slow, np.full(len(turn_xy), 0.35), np.ones(len(back_xy))])
        else:
            xy = np.concatenate([xy, xy[::-1]])
            heading = np.concatenate([heading, heading[::-1] + np.pi])
            slow = np.concatenate([slow, np.ones(len(slow))])
        heading = np.unwrap(heading)
    # smooth the heading over +-0.4 m so the camera yaw has no kinks (turn entry/exit, reversal)
    win = int(0.4 / DS)
    kern = np.ones(2 * win + 1) / (2 * win + 1)
    padded = np.concatenate([np.full(win, heading[0]), heading, np.full(win, heading[-1])])
    heading_s = np.convolve(padded, kern, mode="valid")
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(xy, axis=0), axis=1))])
    s = s + np.arange(len(s)) * 1e-9  # strictly increasing even where the path pauses
    curvature = np.gradient(heading_s, s)
    # relative speed: smooth variation of +-10 %, slow in the turn
    rel = slow * (1 + 0.1 * np.sin(2 * np.pi * s / 11.0 + rng.uniform(0, 6)))
    dt = np.diff(s) / rel[:-1]
    t = np.concatenate([[0.0], np.cumsum(dt)])
    t *= params.duration_s / t[-1]
    phases = rng.uniform(0, 2 * np.pi, 8)
    return CameraMotion(m.profile, s, xy, heading_s, curvature, t, params.camera_height_m, phases)
