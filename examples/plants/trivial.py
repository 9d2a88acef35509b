#!/usr/bin/env python3
"""A trivial external plant: answers every input with the same state (upright at rest), for measuring the
round trip of the external-plant protocol (`nmp-ilc run --plant-command "python3 examples/plants/trivial.py"`)."""

import sys


def main():
    hello = sys.stdin.readline().split()
    n = int(hello[3])
    state = " ".join(["0.0"] * n)
    print(state, flush=True)
    out = sys.stdout
    for line in sys.stdin:
        if line.startswith("bye"):
            return 0
        out.write(state + "\n")
        out.flush()
    return 1


if __name__ == "__main__":
    sys.exit(main())
