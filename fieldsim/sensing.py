"""What a simulated robot believes: a noisy, drifting pose (localisation) and what it sees (perception).

Each robot has its own seeded random stream, so asking for perceptions never changes the physics, and the
same seed gives the same beliefs.
"""

from __future__ import annotations

import hashlib
import math
import random

import numpy as np

from casecoord.config.field import LocalisationConfig, PerceptionConfig
from casecoord.domain.percepts import Perception
from fieldsim.world import World


class Normals:
    """Standard normal numbers from a seeded stream, drawn in batches (much cheaper than ``random.gauss``)."""

    def __init__(self, seed: str, batch: int = 4096) -> None:
        self._rng = np.random.default_rng(int.from_bytes(hashlib.sha256(seed.encode()).digest()[:8], "little"))
        self._batch = batch
        self._buf: list[float] = []
        self._i = 0

    def __call__(self, sd: float = 1.0) -> float:
        i = self._i
        if i >= len(self._buf):
            self._refill()
            i = 0
        self._i = i + 1
        return self._buf[i] * sd

    def pair(self, sd: float) -> tuple[float, float]:
        """The next two numbers of the stream, scaled (the same numbers as two calls)."""
        i = self._i
        if i + 2 > len(self._buf):
            return self(sd), self(sd)
        self._i = i + 2
        buf = self._buf
        return buf[i] * sd, buf[i + 1] * sd

    def triple(self, sd: float) -> tuple[float, float, float]:
        """The next three numbers of the stream, scaled (the same numbers as three calls)."""
        i = self._i
        if i + 3 > len(self._buf):
            return self(sd), self(sd), self(sd)
        self._i = i + 3
        buf = self._buf
        return buf[i] * sd, buf[i + 1] * sd, buf[i + 2] * sd

    def _refill(self) -> None:
        self._buf = self._rng.standard_normal(self._batch).tolist()


class Localiser:
    """Believed pose = true pose + per-frame noise + a drift episode's bias.

    An episode starts with probability ``drift_rate * dt`` per frame; its bias grows over the first third of
    ``drift_duration``, holds, and recovers over the last third (the robot re-localises).
    """

    def __init__(self, config: LocalisationConfig, rng: random.Random, normal: Normals) -> None:
        self.config = config
        self.rng = rng
        self.normal = normal
        self.episode_start = -1.0
        self.target = (0.0, 0.0, 0.0)
        self.episodes = 0
        self._noise_theta = math.radians(config.noise_theta)

    def bias(self, t: float) -> tuple[float, float, float]:
        if self.episode_start < 0:
            return (0.0, 0.0, 0.0)
        phase = (t - self.episode_start) / self.config.drift_duration
        if phase >= 1.0:
            self.episode_start = -1.0
            return (0.0, 0.0, 0.0)
        env = min(1.0, 3.0 * phase, 3.0 * (1.0 - phase))
        bx, by, bth = self.target
        return (bx * env, by * env, bth * env)

    def believe(self, t: float, dt: float, x: float, y: float, theta: float) -> tuple[float, float, float]:
        c, rng = self.config, self.rng
        if self.episode_start < 0 and rng.random() < c.drift_rate * dt:
            self.episode_start = t
            self.episodes += 1
            self.target = (rng.gauss(0.0, c.drift_xy), rng.gauss(0.0, c.drift_xy),
                           math.radians(rng.gauss(0.0, c.drift_theta)))
        if self.episode_start < 0:
            bx = by = bth = 0.0
        else:
            bx, by, bth = self.bias(t)
        nth, nx, ny = self.normal.triple(1.0)
        th = theta + bth + self._noise_theta * nth
        th = (th + math.pi) % (2 * math.pi) - math.pi
        sd = c.noise_xy
        return (x + bx + sd * nx, y + by + sd * ny, th)


class Senses:
    """Localisation and perception of every robot of a world."""

    def __init__(self, world: World, seed: int = 0, localisation: LocalisationConfig | None = None,
                 perception: PerceptionConfig | None = None) -> None:
        self.world = world
        self.loc_config = localisation or world.config.localisation
        self.config = perception or world.config.perception
        n = len(world.ids)
        ids = world.ids
        self.localisers = [
            Localiser(self.loc_config, random.Random(f"{seed}:loc:{ids[i]}"), Normals(f"{seed}:locn:{ids[i]}"))
            for i in range(n)
        ]
        self._fov = math.radians(self.config.fov_half)
        self.normals = [Normals(f"{seed}:see:{world.ids[i]}") for i in range(n)]
        self.last_ball: list[tuple[float, float] | None] = [None] * n
        self.last_seen = [-math.inf] * n
        self.odometry = [(0.0, 0.0, 0.0)] * n  # each robot's dead reckoning, from where it was switched on
        self._stepped = [(world.x[i], world.y[i], world.th[i]) for i in range(n)]
        self._odo_normals = [Normals(f"{seed}:odo:{ids[i]}") for i in range(n)]

    def _odometry(self, i: int) -> tuple[float, float, float]:
        """Integrate the step since the last frame, with an error proportional to it."""
        w = self.world
        x0, y0, th0 = self._stepped[i]
        x, y, th = w.x[i], w.y[i], w.th[i]
        self._stepped[i] = (x, y, th)
        ox, oy, oth = self.odometry[i]
        dx, dy = x - x0, y - y0
        if dx or dy or th != th0:
            c, s = math.cos(th0), math.sin(th0)
            fwd, left = c * dx + s * dy, -s * dx + c * dy
            dth = (th - th0 + math.pi) % (2 * math.pi) - math.pi
            ef, el, eth = self._odo_normals[i].triple(self.loc_config.odometry_noise)
            fwd, left, dth = fwd * (1 + ef), left * (1 + el), dth * (1 + eth)
            c, s = math.cos(oth), math.sin(oth)
            ox, oy = ox + c * fwd - s * left, oy + s * fwd + c * left
            oth = (oth + dth + math.pi) % (2 * math.pi) - math.pi
            self.odometry[i] = (ox, oy, oth)
        return ox, oy, oth

    def perceive(self, i: int) -> Perception:
        """Robot i's perception of the current frame (call once per robot per frame).

        Written out for speed (the in-process engine calls it for every robot every frame); a bearing is worked
        out only for what is within range."""
        w, c, normal = self.world, self.config, self.normals[i]
        xs, ys = w.x, w.y
        rx, ry, rth = xs[i], ys[i], w.th[i]
        t = w.t
        px, py, pth = self.localisers[i].believe(t, w.config.sim.dt, rx, ry, rth)
        cp, sp = math.cos(pth), math.sin(pth)
        holding = w.holder == i
        seen = False
        fov, max_range = self._fov, c.max_range
        hc, hs = math.cos(rth), math.sin(rth)  # the true pose, once per frame
        hypot, atan2 = math.hypot, math.atan2
        dx, dy = w.bx - rx, w.by - ry
        lx, ly = hc * dx + hs * dy, -hs * dx + hc * dy
        d = hypot(lx, ly)
        if holding or (d <= max_range and abs(atan2(ly, lx)) <= fov):
            nx, ny = normal.pair(c.ball_noise + c.ball_noise_per_m * d / 1000.0)
            lx, ly = lx + nx, ly + ny
            self.last_ball[i] = (px + cp * lx - sp * ly, py + sp * lx + cp * ly)
            self.last_seen[i] = t
            seen = True
        mates: list[tuple[str, float, float]] = []
        opps: list[tuple[float, float]] = []
        if c.see_robots:
            ids, teams = w.ids, w.team
            mine = teams[i]
            noise, per_m = 2 * c.ball_noise, c.ball_noise_per_m
            for j in range(len(ids)):
                if j == i:
                    continue
                dx, dy = xs[j] - rx, ys[j] - ry
                lx, ly = hc * dx + hs * dy, -hs * dx + hc * dy
                d = hypot(lx, ly)
                if d > max_range or abs(atan2(ly, lx)) > fov:
                    continue
                nx, ny = normal.pair(noise + per_m * d / 1000.0)
                lx, ly = lx + nx, ly + ny
                gx, gy = px + cp * lx - sp * ly, py + sp * lx + cp * ly
                if teams[j] == mine:
                    mates.append((ids[j], gx, gy))
                else:
                    opps.append((gx, gy))
        age = 0.0 if seen else t - self.last_seen[i]
        return Perception(w.ids[i], t, w.frame, px, py, pth, self.last_ball[i], seen, age, holding,
                          tuple(mates), tuple(opps), self._odometry(i))
