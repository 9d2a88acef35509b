#!/usr/bin/env python3
"""Johansson's quadruple tank (2000) at P+, a plant with two inputs, as an external plant of
`nmp-ilc run --preset quadruple-tank --plant-command "python3 examples/plants/quadruple_tank.py"`.

Python standard library only. Speaks the external-plant protocol over stdin/stdout with m = 2 inputs:

    tool  -> plant   hello 1 <control_period_s> <state_dim> <name_1> ... <name_n>
    plant -> tool    <h1> <h2> <h3> <h4>      the levels at t = 0 [cm] (the equilibrium at 3.15 V)
    tool  -> plant   <v1> <v2>                the pump voltages [V], held for one control period (RK4)
    plant -> tool    <h1> <h2> <h3> <h4>      the levels one control period later
    tool  -> plant   bye                      exit with status 0

The defaults are the true plant of the `quadruple-tank` preset; --gamma1 0.344 is its model-error case
(the zero moves from 0.0128 to 0.0181 rad/s).
"""

import argparse
import math
import sys

EQUILIBRIUM = [12.441864220183483, 13.166812925360238, 4.730260670665678, 4.986334403669725]


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--gamma1", type=float, default=0.43, help="flow split of pump 1 to tank 1")
    p.add_argument("--gamma2", type=float, default=0.34, help="flow split of pump 2 to tank 2")
    a = p.parse_args()
    area = [28.0, 32.0, 28.0, 32.0]
    outlet = [0.071, 0.057, 0.071, 0.057]
    k1, k2, g = 3.14, 3.29, 981.0
    g1, g2 = a.gamma1, a.gamma2

    def field(z, v1, v2):
        q = [o * math.sqrt(2.0 * g * max(zi, 0.0)) for o, zi in zip(outlet, z)]
        return [
            (-q[0] + q[2] + g1 * k1 * v1) / area[0],
            (-q[1] + q[3] + g2 * k2 * v2) / area[1],
            (-q[2] + (1.0 - g2) * k2 * v2) / area[2],
            (-q[3] + (1.0 - g1) * k1 * v1) / area[3],
        ]

    def rk4(z, v1, v2, h):
        k1_ = field(z, v1, v2)
        k2_ = field([zi + 0.5 * h * ki for zi, ki in zip(z, k1_)], v1, v2)
        k3_ = field([zi + 0.5 * h * ki for zi, ki in zip(z, k2_)], v1, v2)
        k4_ = field([zi + h * ki for zi, ki in zip(z, k3_)], v1, v2)
        return [zi + h / 6.0 * (a1 + 2.0 * (a2 + a3) + a4) for zi, a1, a2, a3, a4 in zip(z, k1_, k2_, k3_, k4_)]

    hello = sys.stdin.readline().split()
    if len(hello) < 4 or hello[0] != "hello" or hello[1] != "1" or int(hello[3]) != 4:
        print(f"quadruple_tank.py: expected 'hello 1 <h> 4 ...', got {hello!r}", file=sys.stderr)
        return 2
    h = float(hello[2])
    z = list(EQUILIBRIUM)
    print(" ".join(repr(v) for v in z), flush=True)
    for line in sys.stdin:
        words = line.split()
        if words == ["bye"]:
            return 0
        if len(words) != 2:
            print(f"quadruple_tank.py: expected two inputs, got {line.strip()!r}", file=sys.stderr)
            return 2
        z = rk4(z, float(words[0]), float(words[1]), h)
        print(" ".join(repr(v) for v in z), flush=True)
    print("quadruple_tank.py: end of input before bye", file=sys.stderr)
    return 1


if __name__ == "__main__":
    sys.exit(main())
