"""Where the sloped tank's pressure error sits: the last frame of a log of
cases/examples/sloped-tank.ron, (p - rho0 g (H - y)) / (rho0 g H) over the fluid below the top
two rows, by region (within 3 dx of the left wall, the floor, the bump, the sloping wall; the
interior beyond), and the boundary particles' own error by wall (below the water).

    python3 sloped_tank_errors.py RUN.mcap DX      (pip install ./python first: sphlog)
"""

import sys

import numpy as np
import sphlog

H, RHO0, G = 0.5, 1000.0, 9.81
# The scene's wall polyline (its 17 bump points: a half circle of radius 0.1 m about (0.4, 0)).
ANGLES = np.linspace(0.0, np.pi, 17)[1:-1]
WALL = np.array(
    [(0.0, 0.8), (0.0, 0.0), (0.3, 0.0)]
    + [(0.4 - 0.1 * np.cos(a), 0.1 * np.sin(a)) for a in ANGLES]
    + [(0.5, 0.0), (1.0, 0.0), (1.461880215, 0.8)]
)


def wall_distance(x):
    d = np.full(len(x), np.inf)
    for a, b in zip(WALL[:-1], WALL[1:]):
        ab = b - a
        t = np.clip(((x - a) @ ab) / (ab @ ab), 0.0, 1.0)
        d = np.minimum(d, np.linalg.norm(x - (a + t[:, None] * ab), axis=1))
    return d


def regions(x, near):
    r = np.full(len(x), "interior", dtype=object)
    r[near & (x[:, 0] < 0.05)] = "left wall"
    bump = near & (np.hypot(x[:, 0] - 0.4, x[:, 1]) < 0.1 + near_dx * dx) & (r == "interior")
    r[bump] = "bump"
    r[near & (x[:, 1] < near_dx * dx) & (r == "interior")] = "floor"
    r[near & (x[:, 0] > 0.95) & (r == "interior")] = "sloping wall"
    r[near & (r == "interior")] = "other"
    return r


def error(fr, kind):
    m = fr.kind_mask(kind)
    x, p = fr.fields["position"][m], fr.fields["pressure"][m][:, 0]
    return x, (p - RHO0 * G * (H - x[:, 1])) / (RHO0 * G * H)


log, dx, near_dx = sphlog.open(sys.argv[1]), float(sys.argv[2]), 3.0
frame = list(log.frames())[-1]
x, e = error(frame, "fluid")
below = x[:, 1] < H - 2 * dx
print(f"t = {frame.time:.3f} s, {len(e)} fluid particles: RMS {np.sqrt(np.mean(e[below] ** 2)):.2%}")
r = regions(x, wall_distance(x) < near_dx * dx)
for name in ["left wall", "floor", "bump", "sloping wall", "other", "interior"]:
    s = (r == name) & below
    if s.any():
        print(f"  fluid {name:13s} n = {s.sum():5d}  mean {np.mean(e[s]):+.2%}  RMS {np.sqrt(np.mean(e[s] ** 2)):.2%}")
if "dynamic_boundary" in frame.labels:
    xb, eb = error(frame, "dynamic_boundary")
    rb = regions(xb, np.ones(len(xb), dtype=bool))
    for name in ["left wall", "floor", "bump", "sloping wall"]:
        s = (rb == name) & (xb[:, 1] < H - 2 * dx)  # below the water
        if s.any():
            print(f"  boundary {name:10s} n = {s.sum():5d}  mean {np.mean(eb[s]):+.2%}")
