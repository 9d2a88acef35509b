#!/usr/bin/env python3
"""The inverted pendulum on a cart, eq. (2) of the paper, as an external plant of `nmp-ilc run --plant-command`.

Python standard library only. Speaks the external-plant protocol over stdin/stdout:

    tool  -> plant   hello 1 <control_period_s> <state_dim> <name_1> ... <name_n>
    plant -> tool    <z_1> ... <z_n>          the measurement at t = 0 (this plant's initial state)
      (protocol 2, `--plant-protocol 2`: the tool says hello 2, and this plant first answers `hello 2`, with
      no capability words: it can do nothing beyond protocol 1)
    tool  -> plant   <u>                      held for one control period (RK4, --substeps steps)
    plant -> tool    <z_1> ... <z_n>          the measurement one control period later
    tool  -> plant   bye                      exit with status 0

The defaults are the true plant of the `paper` preset (no disturbance, no friction, one RK4 step per control
period), computed in the same order of operations as the Rust simulation, so that
`nmp-ilc run --plant-command "python3 examples/plants/cart_pole.py"` reproduces `nmp-ilc run`. The exact
Coulomb friction of the Rust simulation ("switched", stick and slip located within the step) is not
implemented here: --coulomb needs --coulomb-smoothing > 0 (tanh) or --sampled-sign (sgn at the RK4 stages).
"""

import argparse
import math
import sys


def parse_args():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--cart-mass", type=float, default=1.378, help="m_c [kg]")
    p.add_argument("--pendulum-mass", type=float, default=0.051, help="m_p [kg]")
    p.add_argument("--gravity", type=float, default=9.81, help="g [m/s^2]")
    p.add_argument("--length", type=float, default=0.352, help="l [m], pivot to mass")
    p.add_argument("--initial-state", type=float, nargs=4, default=[0.13, -0.13, -0.1, 0.2],
                   metavar=("X", "X_DOT", "THETA", "THETA_DOT"), help="z(0)")
    p.add_argument("--disturbance-amplitude", type=float, default=0.0, help="A of d(t) = A sin(2 pi f t) [N]")
    p.add_argument("--disturbance-frequency", type=float, default=1.0, help="f [Hz]")
    p.add_argument("--coulomb", type=float, default=0.0, help="F_c of F_fr = F_c sgn(v) + b v [N]")
    p.add_argument("--viscous", type=float, default=0.0, help="b [N s/m]")
    p.add_argument("--coulomb-smoothing", type=float, default=0.0, help="eps: sgn(v) -> tanh(v / eps) [m/s]")
    p.add_argument("--sampled-sign", action="store_true", help="exact sgn evaluated at the RK4 stages")
    p.add_argument("--substeps", type=int, default=1, help="RK4 steps per control period")
    a = p.parse_args()
    if a.coulomb > 0.0 and a.coulomb_smoothing <= 0.0 and not a.sampled_sign:
        p.error("--coulomb with exact sgn needs --coulomb-smoothing > 0 or --sampled-sign "
                "(the switched stick-slip model is in the Rust simulation only)")
    if a.substeps < 1:
        p.error("--substeps must be >= 1")
    return a


def main():
    a = parse_args()
    m_c, m_p, g, l = a.cart_mass, a.pendulum_mass, a.gravity, a.length
    omega = 2.0 * math.pi * a.disturbance_frequency

    def friction(v):
        if a.coulomb_smoothing > 0.0:
            sign = math.tanh(v / a.coulomb_smoothing)
        else:
            sign = 1.0 if v > 0.0 else (-1.0 if v < 0.0 else 0.0)
        return a.coulomb * sign + a.viscous * v

    def field(t, z, u):
        d = 0.0 if a.disturbance_amplitude == 0.0 else a.disturbance_amplitude * math.sin(omega * t)
        force = u + d - friction(z[1])
        s, c = math.sin(z[2]), math.cos(z[2])
        w2 = z[3] * z[3]
        inv_m = 1.0 / (m_c + m_p * s * s)
        x_acc = (-m_p * g * s * c + m_p * l * w2 * s + force) * inv_m
        th_acc = ((m_c + m_p) * g / l * s - m_p * w2 * s * c - force * c / l) * inv_m
        return [z[1], x_acc, z[3], th_acc]

    def rk4(t, z, u, h):
        k1 = field(t, z, u)
        k2 = field(t + 0.5 * h, [zi + ki * (0.5 * h) for zi, ki in zip(z, k1)], u)
        k3 = field(t + 0.5 * h, [zi + ki * (0.5 * h) for zi, ki in zip(z, k2)], u)
        k4 = field(t + h, [zi + ki * h for zi, ki in zip(z, k3)], u)
        return [zi + (a1 + (a2 + a3) * 2.0 + a4) * (h / 6.0) for zi, a1, a2, a3, a4 in zip(z, k1, k2, k3, k4)]

    hello = sys.stdin.readline().split()
    if len(hello) < 4 or hello[0] != "hello" or hello[1] not in ("1", "2"):
        print(f"cart_pole.py: expected 'hello 1 ...' or 'hello 2 ...', got {hello!r}", file=sys.stderr)
        return 2
    if hello[1] == "2":
        print("hello 2", flush=True)  # the capabilities of this plant: none beyond protocol 1
    h = float(hello[2])
    if int(hello[3]) != 4:
        print(f"cart_pole.py: the tool expects {hello[3]} states, this plant has 4", file=sys.stderr)
        return 2
    z = list(a.initial_state)
    print(" ".join(repr(v) for v in z), flush=True)
    sample = 0
    for line in sys.stdin:
        word = line.strip()
        if word == "bye":
            return 0
        u = float(word)
        t = sample * h
        if a.substeps == 1:
            z = rk4(t, z, u, h)
        else:
            hs = h / a.substeps
            for s in range(a.substeps):
                z = rk4(t + s * hs, z, u, hs)
        sample += 1
        print(" ".join(repr(v) for v in z), flush=True)
    print("cart_pole.py: end of input before bye", file=sys.stderr)
    return 1


if __name__ == "__main__":
    sys.exit(main())
