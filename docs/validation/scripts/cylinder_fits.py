"""The DFG cylinder's pressure drag and pressure difference read from a log's frames by a first-
and a second-order moving-least-squares fit (Wendland C2 weights at h = 2 dx, the fluid within
2h of each point, the exact circle sampled every dx/2), averaged over the frames in (T0, T1]:
how much the choice of fit moves the figures at a resolution, from frames alone (the engine's
`fit: second` does it every stats step; this reads a log that was run without it).

    python3 cylinder_fits.py RUN.mcap T0 T1      (pip install ./python numpy scipy first)
"""

import sys

import numpy as np
import sphlog
from scipy.spatial import cKDTree

R, CENTRE = 0.05, np.array([0.2, 0.2])
Q = 0.5 * 1.0 * 0.2**2 * 0.1  # rho U_mean^2 D / 2: force -> coefficient


def wendland(q):
    return np.where(q < 2, (1 - q / 2) ** 4 * (2 * q + 1), 0)


def main(path, lo, hi):
    log = sphlog.open(path)
    dx = 0.1 / log.scene["case"]["d_over_dx"]
    h = 2 * dx
    n = int(round(np.pi * 0.1 / (dx / 2)))
    angles = (np.arange(n) + 0.5) * 2 * np.pi / n
    rows = []
    for i, t in enumerate(log.frame_times()):
        if not lo < t <= hi:
            continue
        frame = log.frame(i)
        fluid = frame.kind_mask("fluid")
        xy, p = frame.fields["position"][fluid], frame.fields["pressure"][fluid, 0]
        tree = cKDTree(xy)

        def fit(x, order):
            near = tree.query_ball_point(x, 2 * h)
            d = xy[near] - x
            w = np.sqrt(wendland(np.hypot(d[:, 0], d[:, 1]) / h))
            a = np.c_[np.ones(len(d)), d]
            if order == 2:
                a = np.c_[a, d[:, 0] ** 2, d[:, 0] * d[:, 1], d[:, 1] ** 2]
            return np.linalg.lstsq(a * w[:, None], p[near] * w, rcond=None)[0][0]

        row = []
        for order in (1, 2):
            normals = np.c_[np.cos(angles), np.sin(angles)]
            drag = sum(-fit(CENTRE + R * nrm, order) * nrm[0] for nrm in normals) * R * 2 * np.pi / n
            dp = fit(np.array([0.15, 0.2]), order) - fit(np.array([0.25, 0.2]), order)
            row += [drag / Q, dp]
        rows.append(row)
    a = np.array(rows)
    print(f"{len(a)} frames in ({lo}, {hi}] s, D/dx = {0.1 / dx:.0f}")
    print(f"pressure drag coefficient: first-order {a[:, 0].mean():.4f}, second-order {a[:, 2].mean():.4f}")
    print(f"p(0.15, 0.2) - p(0.25, 0.2): first-order {a[:, 1].mean():.4f} Pa, second-order {a[:, 3].mean():.4f} Pa")


if __name__ == "__main__":
    main(sys.argv[1], float(sys.argv[2]), float(sys.argv[3]))
