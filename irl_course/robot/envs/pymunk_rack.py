"""The swinging hook rack in the plane (pymunk): ``irl_course/PymunkRack-v0``.

The thesis's DMRI use case 3 hangs meat on a "Christmas tree" rack that hangs from a ceiling rail and swings
when touched (thesis chapter 4; the reach tasks of chapter 7 leave the motion out). This env makes that
playable in a vertical plane (x right, y up, metres): the rack is a rigid body on a pivot at the ceiling,
released from a seeded angle so it swings under gravity; the TCP is a kinematic disc (it pushes the rack,
the rack cannot push it) moved by relative actions; the task is to bring the TCP to the tip of one hook of
the moving rack.

* Actions: ``Box(-0.02, 0.02, (2,))`` metres per step (clipped into the box; NaN raises ``ValueError``), or
  ``Discrete(4)`` (+x, -x, +y, -y by 0.02 m) with ``continuous=False``. The TCP stays inside
  x in [-1, 1], y in [0.05, 1.2] m.
* Observation (float32): ``[tcp (2), hook tip (2), hook tip - tcp (2), rack angle (rad), rack angular
  velocity (rad/s, clipped to +-20)]``.
* Reward ``-||hook tip - tcp||`` (m); success (terminated) within ``tolerance`` (0.03 m); truncated after
  ``max_steps`` (200) steps of 0.05 s (5 physics substeps each). ``info["contact"]`` says whether the TCP
  touches the rack.
* Determinism: ``reset(seed=...)`` rebuilds the pymunk space from scratch, so the same seed gives the same
  trajectory for the same actions.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pymunk

PIVOT = (0.0, 1.3)
POST_LENGTH = 0.9
HOOK_TIERS = ((0.35, 0.18), (0.6, 0.14), (0.85, 0.10))  # (depth below the pivot, hook length), m
STEP_SIZE = 0.02
DT, SUBSTEPS = 0.05, 5
X_RANGE, Y_RANGE = (-1.0, 1.0), (0.05, 1.2)
MAX_OMEGA = 20.0  # rad/s, the observation's bound (clipped)
MOVES = np.array([[1, 0], [-1, 0], [0, 1], [0, -1]], dtype=float)


class PymunkRackEnv(gym.Env):
    """Reach a hook of the swinging rack. Keyword arguments: ``continuous`` (True), ``hook`` (which of the six
    hooks, 0..5, or None for a seeded random one), ``max_angle`` (release angle range, 0.35 rad),
    ``tolerance`` (0.03 m), ``max_steps`` (200), ``render_mode`` ("rgb_array")."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(self, *, continuous: bool = True, hook: int | None = None, max_angle: float = 0.35,
                 tolerance: float = 0.03, max_steps: int = 200, render_mode: str | None = None):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be 'rgb_array' or None, got {render_mode!r}")
        if hook is not None and not 0 <= hook < 2 * len(HOOK_TIERS):
            raise ValueError(f"hook must be in 0..{2 * len(HOOK_TIERS) - 1} or None, got {hook}")
        self.continuous, self.hook, self.max_angle = continuous, hook, max_angle
        self.tolerance, self.max_steps, self.render_mode = tolerance, max_steps, render_mode
        self.action_space = (gym.spaces.Box(-STEP_SIZE, STEP_SIZE, (2,), dtype=np.float32) if continuous
                             else gym.spaces.Discrete(4))
        low = np.array([-2.0] * 6 + [-np.pi, -MAX_OMEGA], dtype=np.float32)
        self.observation_space = gym.spaces.Box(low, -low, dtype=np.float32)
        self._build(np.random.default_rng(0))

    # -- the pymunk world, rebuilt on every reset ------------------------------------------------------
    def _build(self, rng: np.random.Generator) -> None:
        space = pymunk.Space()
        space.gravity = (0.0, -9.81)
        space.damping = 0.98  # a little air and bearing friction per second
        rack = pymunk.Body()  # mass and moment from the shapes' density (pymunk 7)
        rack.position = PIVOT
        shapes = [pymunk.Segment(rack, (0, 0), (0, -POST_LENGTH), 0.02)]
        self.hook_tips = []
        for depth, length in HOOK_TIERS:
            for side in (-1, 1):
                end = (side * length, -depth)
                shapes.append(pymunk.Segment(rack, (0, -depth), end, 0.008))
                tip = (side * length, -depth + 0.04)
                shapes.append(pymunk.Segment(rack, end, tip, 0.008))
                self.hook_tips.append(tip)
        for s in shapes:
            s.density = 20.0
            s.friction = 0.5
        rack.angle = float(rng.uniform(-self.max_angle, self.max_angle))
        pivot = pymunk.PivotJoint(space.static_body, rack, PIVOT)
        space.add(rack, *shapes, pivot)
        tcp = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        tcp.position = (float(rng.uniform(0.5, 0.9)) * (1 if rng.random() < 0.5 else -1), float(rng.uniform(0.2, 0.6)))
        tcp_shape = pymunk.Circle(tcp, 0.02)
        space.add(tcp, tcp_shape)
        self.space, self.rack, self.rack_shapes, self.tcp_body, self.tcp_shape = space, rack, shapes, tcp, tcp_shape
        self.target = int(rng.integers(len(self.hook_tips))) if self.hook is None else self.hook

    def _tip(self) -> np.ndarray:
        return np.array(self.rack.local_to_world(self.hook_tips[self.target]))

    def _obs(self) -> np.ndarray:
        tcp, tip = np.array(self.tcp_body.position), self._tip()
        angle = np.arctan2(np.sin(self.rack.angle), np.cos(self.rack.angle))
        omega = np.clip(self.rack.angular_velocity, -MAX_OMEGA, MAX_OMEGA)
        return np.concatenate([tcp, tip, tip - tcp, [angle, omega]]).astype(np.float32)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        if options:   # it ignored them silently: say so instead (the hook and the scene are constructor arguments)
            raise ValueError(f"PymunkRack-v0's reset takes no options, got {sorted(options)}; pass hook= etc. to "
                             "gymnasium.make instead")
        super().reset(seed=seed)
        self._build(self.np_random)
        self.steps = 0
        return self._obs(), {"hook": self.target}

    def step(self, action):
        if self.continuous:
            a = np.asarray(action, dtype=float)
            if a.shape != (2,):
                raise ValueError(f"a continuous action must have shape (2,) (metres), got {a.shape}")
            if not np.all(np.isfinite(a)):
                raise ValueError(f"the action contains NaN or infinite values: {a.tolist()}")
            delta = np.clip(a, -STEP_SIZE, STEP_SIZE)
        else:
            if not (isinstance(action, (int, np.integer)) and 0 <= action < 4):
                raise ValueError(f"a discrete action must be an integer in 0..3, got {action!r}")
            delta = MOVES[int(action)] * STEP_SIZE
        pos = np.array(self.tcp_body.position)
        target = np.clip(pos + delta, [X_RANGE[0], Y_RANGE[0]], [X_RANGE[1], Y_RANGE[1]])
        self.tcp_body.velocity = tuple((target - pos) / DT)  # kinematic: it moves, pushing what it meets
        contact = False
        for _ in range(SUBSTEPS):
            self.space.step(DT / SUBSTEPS)
            contact = contact or bool(self.space.shape_query(self.tcp_shape))
        self.tcp_body.velocity = (0.0, 0.0)
        self.tcp_body.position = tuple(target)
        self.steps += 1
        obs = self._obs()
        distance = float(np.hypot(obs[4], obs[5]))
        success = distance <= self.tolerance
        truncated = not success and self.steps >= self.max_steps
        info = {"distance": distance, "is_success": success, "contact": contact}
        return obs, -distance, success, truncated, info

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        return rasterise(self, 320, 240)


def _stamp(img, pts, radius, colour):
    h, w = img.shape[:2]
    yy, xx = np.mgrid[-radius:radius + 1, -radius:radius + 1]
    disk = (yy**2 + xx**2) <= radius**2
    for x, y in np.round(pts).astype(int):
        ys, xs = y + yy[disk], x + xx[disk]
        ok = (ys >= 0) & (ys < h) & (xs >= 0) & (xs < w)
        img[ys[ok], xs[ok]] = colour


def rasterise(env: PymunkRackEnv, width: int, height: int) -> np.ndarray:
    """A small numpy rasteriser: ceiling, rack segments, target hook (green), TCP (orange); uint8 RGB."""
    img = np.full((height, width, 3), 255, dtype=np.uint8)
    scale = min(width / 2.4, height / 1.45)

    def px(p):
        p = np.atleast_2d(p)
        return np.stack([width / 2 + p[:, 0] * scale, height - 10 - p[:, 1] * scale], 1)

    img[: max(int(height - 10 - 1.32 * scale), 1)] = (225, 225, 225)  # the ceiling
    img[int(height - 10):] = (200, 190, 170)  # the floor
    for s in env.rack_shapes:
        a, b = np.array(env.rack.local_to_world(s.a)), np.array(env.rack.local_to_world(s.b))
        n = max(int(np.linalg.norm(b - a) * scale), 2)
        _stamp(img, px(a + np.linspace(0, 1, n)[:, None] * (b - a)), max(int(s.radius * scale), 1), (110, 80, 50))
    _stamp(img, px(env._tip()), 4, (40, 160, 60))
    _stamp(img, px(np.array(env.tcp_body.position)), 5, (240, 130, 20))
    _stamp(img, px(np.array(PIVOT)), 3, (0, 0, 0))
    return img
