#!/usr/bin/env python3
"""W3 in numpy: 1000 independent chains of 10 robots (a scripted leader and 9 followers on
eq. (9) of Gustavi, Hu & Karasalo 2005), vectorised over the chains, for comparison with
`swath bench --workload W3`.

The same chains as `swath_sim::bench::w3_chain`: leader k starts at (0, 100 k) heading +x and
drives at speed 1, alternating 5 s straight and 5 s turning at +-0.05 rad/s (even chains turn
left first); followers on the right at spacing 2, gains (2, 1, 2), the first follower started
off its equilibrium by (0.3, -0.2, 0.1). Ideal (d, beta) and alpha, messages in the same period,
no rays; exact hold-and-arc integration; ground-truth errors (the max of |d_err|, |beta_err|,
|gamma| after half the run) every step. 1000 steps at dt = 0.01.

Along a chain the followers are sequential (each needs its predecessor's command of the same
period); each step is 9 vectorised follower updates over all 1000 chains, then one vectorised
move of all 10 000 robots.

Run: python3 benches/peers/w3.py [--chains N] [--steps N]   (numpy: pip install numpy)
"""

import argparse
import time

import numpy as np

from peers_args import int_in

DT = 0.01
ROBOTS = 10
L, A, B, C = 2.0, 2.0, 1.0, 2.0
SIGMA = 1.0  # followers on the right
TURN = 0.05


def wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


def arc(x, y, phi, v, w):
    h = 0.5 * w * DT
    small = np.abs(h) < 1e-4
    sinc = np.where(small, 1 - h * h / 6, np.sin(h) / np.where(small, 1.0, h))
    chord = v * DT * sinc
    d = phi + h
    return x + chord * np.cos(d), y + chord * np.sin(d), wrap(phi + 2 * h)


def run(chains, steps):
    k = np.arange(chains)
    x = np.zeros((chains, ROBOTS))
    y = (100.0 * k)[:, None] - L * np.arange(ROBOTS)[None, :]
    phi = np.zeros((chains, ROBOTS))
    x[:, 1], y[:, 1], phi[:, 1] = 0.3, y[:, 1] - 0.2, 0.1
    first_turn = np.where(k % 2 == 0, TURN, -TURN)
    v = np.zeros((chains, ROBOTS))
    w = np.zeros((chains, ROBOTS))
    max_err = np.zeros(3)
    settle = 0.5 * steps * DT
    for step in range(steps):
        t = step * DT
        segment = int(t // 5.0) % 4
        v[:, 0] = 1.0
        w[:, 0] = first_turn if segment == 1 else -first_turn if segment == 3 else 0.0
        dx = x[:, :-1] - x[:, 1:]
        dy = y[:, :-1] - y[:, 1:]
        d = np.hypot(dx, dy)
        theta = np.arctan2(dy, dx)
        beta = wrap(theta - phi[:, 1:])
        alpha = wrap(phi[:, :-1] - theta - np.pi)
        gamma = wrap(np.pi - alpha - beta)
        d_err = d - L
        beta_err = wrap(SIGMA * np.pi / 2 - beta)
        for i in range(1, ROBOTS):
            w[:, i] = SIGMA * B * v[:, i - 1] * d_err[:, i - 1] - C * gamma[:, i - 1] + w[:, i - 1]
            v[:, i] = SIGMA * A * L * beta_err[:, i - 1] + SIGMA * L * w[:, i] + v[:, i - 1]
        if t >= settle:
            max_err = np.maximum(max_err, [np.abs(d_err).max(), np.abs(beta_err).max(), np.abs(gamma).max()])
        x, y, phi = arc(x, y, phi, v, w)
    return max_err, (x[0, 0], y[0, 0], phi[0, 0]), (x[0, -1], y[0, -1], phi[0, -1])


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--chains", type=int_in(1, 10**6), default=1000)
    ap.add_argument("--steps", type=int_in(1, 10**8), default=1000)
    args = ap.parse_args()
    start = time.perf_counter()
    err, lead, last = run(args.chains, args.steps)
    seconds = time.perf_counter() - start
    robot_steps = ROBOTS * args.chains * args.steps
    print(
        f"W3 numpy: {args.chains} chains x {ROBOTS} robots x {args.steps} steps in {seconds:.3f} s: "
        f"{robot_steps / seconds:.3e} robot-steps/s"
    )
    print(f"  max |d_err|, |beta_err|, |gamma| over the second half: {[float(e) for e in err]}")
    print(f"  chain 0 final poses: leader {[float(c) for c in lead]}, robot {ROBOTS} {[float(c) for c in last]}")


if __name__ == "__main__":
    main()
