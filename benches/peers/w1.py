#!/usr/bin/env python3
"""W1 in numpy: the paper-convex run (Gustavi, Hu & Karasalo 2005, section 4) as a researcher
would write it, for comparison with `swath bench --workload W1`.

One leader servoes the ellipse x = 20 cos t, y = 15 + 10 sin t from outside at d_w = 5 with three
ideal range sensors (0, pi/4, pi/2 toward the wall, range 12, ray casts against the ellipse in
closed form); a quadratic least-squares fit (np.polyfit, one 3-sigma trimming pass) of the last
300 wall points in a semi-local frame, refit every 5 steps, the frame moved every
clamp(tau1 - tau2 |a|, 0.25, 2) s; the virtual-vehicle law of eq. (13); two followers on eq. (9)
with ideal (d, beta) and alpha; exact hold-and-arc integration; ground-truth errors and the
distance of every robot to the wall (Newton on the ellipse) every step. 150 s at dt = 0.01.

Not modelled (swath does them, they cost little here): lost contact and backtracking (never
triggered on this wall), wall-collision checks, robot-contact counting. Vectorised where it is
natural (the three rays, the fit, the moves of all robots, the distances); the chain of followers
is sequential by nature (each needs its predecessor's command of the same period).

Run: python3 benches/peers/w1.py [--steps N]   (numpy: pip install numpy)
"""

import argparse
import time

import numpy as np

from peers_args import int_in

# paper-convex.toml
DT = 0.01
CENTER = np.array([0.0, 15.0])
AXES = np.array([20.0, 10.0])
D_W, SPEED, ELL, GAIN, SLOWDOWN = 5.0, 1.2, 0.5, 2.0, 0.5
FIT_POINTS, REFIT_EVERY, FIT_GATE = 300, 5, 0.5
TAU1, TAU2, FRAME_MIN, FRAME_MAX = 2.0, 4.0, 0.25, 2.0
SENSOR_RANGE = 12.0
MOUNTS = np.array([0.0, np.pi / 4, np.pi / 2])  # wall on the left: sigma_w = +1
L, A, B, C = 4.0, 2.0, 1.0, 2.0
SIGMA = 1.0  # followers on the right
SETTLE = 30.0
FOLD_MARGIN = 1e-3


def wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


def ray_ellipse(origin, angles):
    """Distance along each ray to the ellipse (closed form), np.inf where none within range."""
    d = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    o = (origin - CENTER) / AXES
    dd = d / AXES
    qa = (dd * dd).sum(1)
    qb = 2 * (o * dd).sum(1)
    qc = (o * o).sum() - 1.0
    disc = qb * qb - 4 * qa * qc
    root = np.sqrt(np.maximum(disc, 0.0))
    t1 = (-qb - root) / (2 * qa)
    t2 = (-qb + root) / (2 * qa)
    t = np.where(t1 >= 0, t1, t2)
    ok = (disc >= 0) & (t >= 0) & (t <= SENSOR_RANGE)
    return np.where(ok, t, np.inf)


def ellipse_distance(points):
    """Distance of each point to the ellipse: Newton on the parameter of the closest point."""
    p = points - CENTER
    t = np.arctan2(p[:, 1] * AXES[0], p[:, 0] * AXES[1])
    for _ in range(8):
        c, s = np.cos(t), np.sin(t)
        ex, ey = AXES[0] * c, AXES[1] * s
        dx, dy = -AXES[0] * s, AXES[1] * c
        f = (ex - p[:, 0]) * dx + (ey - p[:, 1]) * dy
        df = dx * dx + dy * dy + (ex - p[:, 0]) * (-ex) + (ey - p[:, 1]) * (-ey)
        t = t - f / df
    q = np.stack([AXES[0] * np.cos(t), AXES[1] * np.sin(t)], axis=1)
    return np.hypot(*(p - q).T)


def to_frame(origin, p):
    """p (world or old frame) in the frame of pose `origin`: R(psi)(p - p0)."""
    c, s = np.cos(origin[2]), np.sin(origin[2])
    d = p - origin[:2]
    return np.stack([c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]], axis=-1)


def fit(points):
    """Quadratic least squares with one trimming pass; None with too few distinct x."""
    x, y = points[:, 0], points[:, 1]
    if np.ptp(x) <= 0:
        return None
    coef = np.polyfit(x, y, 2)
    r = np.abs(y - np.polyval(coef, x))
    keep = r <= max(3 * 1.4826 * np.median(r), FIT_GATE)
    if not keep.all() and keep.sum() >= 3:
        coef = np.polyfit(x[keep], y[keep], 2)
    return coef  # a, b, c


def path_eval(coef, s):
    """Offset path point and tangent at s; None where it folds."""
    a, b, _ = coef
    f = np.polyval(coef, s)
    df = 2 * a * s + b
    w = 1 + df * df
    root = np.sqrt(w)
    bend = D_W * 2 * a / (w * root)
    dp = 1 + bend
    if not dp > FOLD_MARGIN:
        return None
    return np.array([s + D_W * df / root, f - D_W / root]), np.array([dp, df * dp])


def project(coef, target, s):
    """Gauss-Newton for the path parameter closest to target."""
    ev = path_eval(coef, s)
    if ev is None:
        return None
    for _ in range(50):
        pos, tan = ev
        step = (pos - target) @ tan / (tan @ tan)
        bound = np.hypot(*(pos - target)) + D_W + 1
        step = np.clip(step, -bound, bound)
        nxt = path_eval(coef, s - step)
        if nxt is None:
            break
        s, ev = s - step, nxt
        if abs(step) < 1e-10:
            break
    return s


def arc(poses, v, w):
    h = 0.5 * w * DT
    small = np.abs(h) < 1e-4
    sinc = np.where(small, 1 - h * h / 6, np.sin(h) / np.where(small, 1.0, h))
    chord = v * DT * sinc
    d = poses[:, 2] + h
    return np.stack([poses[:, 0] + chord * np.cos(d), poses[:, 1] + chord * np.sin(d), wrap(poses[:, 2] + 2 * h)], 1)


def run(steps):
    poses = np.array([[0.0, 0.0, 0.0], [0.5, -4.5, 0.2], [0.5, -8.5, 0.2]])
    n = len(poses)
    buf = np.zeros((FIT_POINTS, 2))
    count = 0
    head = 0
    frame = poses[0].copy()
    coef = None
    s = 0.0
    next_switch = FRAME_MAX
    v = np.zeros(n)
    w = np.zeros(n)
    max_wall_err = 0.0
    max_err = np.zeros((n - 1, 3))
    min_wall = np.inf
    switches = 0
    for k in range(steps):
        t = k * DT
        leader = poses[0]
        # Sensors: three rays against the ellipse, into the semi-local frame.
        ranges = ray_ellipse(leader[:2], leader[2] + MOUNTS)
        hit = np.isfinite(ranges)
        fpose = np.concatenate([to_frame(frame, leader[:2]), [wrap(leader[2] - frame[2])]])
        if hit.any():
            ang = fpose[2] + MOUNTS[hit]
            pts = fpose[:2] + ranges[hit, None] * np.stack([np.cos(ang), np.sin(ang)], 1)
            for p in pts:
                buf[head] = p
                head = (head + 1) % FIT_POINTS
                count = min(count + 1, FIT_POINTS)
        points = buf[:count]

        def vv():
            ev = path_eval(coef, s) if coef is not None else None
            return None if ev is None else ev[0]

        # Frame switch or refit.
        if coef is not None and t >= next_switch:
            old = vv()
            buf[:count] = to_frame(fpose, buf[:count])
            target = to_frame(fpose, old) if old is not None else np.array([ELL, 0.0])
            frame = leader.copy()
            fpose = np.array([0.0, 0.0, 0.0])
            new = fit(buf[:count])
            if new is not None and (sp := project(new, target, target[0])) is not None:
                coef, s = new, sp
            else:
                coef = None
            a = coef[0] if coef is not None else 0.0
            next_switch = t + np.clip(TAU1 - TAU2 * abs(a), FRAME_MIN, FRAME_MAX)
            switches += 1
        elif hit.any() and k % REFIT_EVERY == 0 and (coef is not None or count >= FIT_POINTS // 2):
            old = vv()
            target = old if old is not None else fpose[:2] + ELL * np.array([np.cos(fpose[2]), np.sin(fpose[2])])
            new = fit(points)
            if new is not None and (sp := project(new, target, target[0])) is not None:
                coef, s = new, sp

        # Leader: virtual vehicle, eq. (13).
        ev = path_eval(coef, s) if coef is not None else None
        if coef is None:
            v[0], w[0] = SPEED, 0.0
        elif ev is None:
            v[0], w[0] = 0.0, 0.0
        else:
            target, tangent = ev
            heading = np.array([np.cos(fpose[2]), np.sin(fpose[2])])
            x_l = fpose[:2] + ELL * heading
            v_t = SPEED * np.exp(-SLOWDOWN * np.hypot(*(target - x_l)))
            to = target - fpose[:2]
            rho = np.hypot(*to)
            dphi = wrap(np.arctan2(to[1], to[0]) - fpose[2])
            th = np.arctan2(tangent[1], tangent[0]) - fpose[2]
            ds = v_t / np.hypot(*tangent)
            v[0] = GAIN * (rho * np.cos(dphi) - ELL) + v_t * np.cos(th)
            w[0] = GAIN * rho / ELL * np.sin(dphi) + v_t / ELL * np.sin(th)
            if path_eval(coef, s + ds * DT) is not None:
                s += ds * DT

        # Followers, eq. (9), in chain order: (d, beta) measured, (v, omega, alpha) sent.
        delta = poses[:-1, :2] - poses[1:, :2]
        d = np.hypot(delta[:, 0], delta[:, 1])
        theta = np.arctan2(delta[:, 1], delta[:, 0])
        beta = wrap(theta - poses[1:, 2])
        alpha = wrap(poses[:-1, 2] - theta - np.pi)
        gamma = wrap(np.pi - alpha - beta)
        d_err = d - L
        beta_err = wrap(SIGMA * np.pi / 2 - beta)
        for i in range(1, n):
            w[i] = SIGMA * B * v[i - 1] * d_err[i - 1] - C * gamma[i - 1] + w[i - 1]
            v[i] = SIGMA * A * L * beta_err[i - 1] + SIGMA * L * w[i] + v[i - 1]

        # Ground truth.
        dist = ellipse_distance(poses[:, :2])
        min_wall = min(min_wall, dist.min())
        if t >= SETTLE:
            max_wall_err = max(max_wall_err, abs(dist[0] - D_W))
            max_err = np.maximum(max_err, np.abs(np.stack([d_err, beta_err, gamma], 1)))

        poses = arc(poses, v, w)
    return max_wall_err, max_err, min_wall, switches


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    # Beyond the settling time, or no error is measured.
    ap.add_argument("--steps", type=int_in(int(SETTLE / DT) + 1, 10**8), default=15000)
    args = ap.parse_args()
    start = time.perf_counter()
    wall_err, err, min_wall, switches = run(args.steps)
    seconds = time.perf_counter() - start
    robot_steps = 3 * args.steps
    print(f"W1 numpy: 3 robots x {args.steps} steps in {seconds:.3f} s: {robot_steps / seconds:.3e} robot-steps/s")
    print(f"  leader max |wall error| after {SETTLE} s: {wall_err:.3e}; frame switches {switches}; min wall distance {min_wall:.3f}")
    print(f"  followers max |d_err|, |beta_err|, |gamma| after {SETTLE} s: {[float(e) for e in err.max(0)]}")


if __name__ == "__main__":
    main()
