#!/usr/bin/env python3
"""A faulty external plant, to see what the tool does when a plant misbehaves: like `trivial.py` (the same state
for every input) until sample FAULT_AT (default 1235), where it answers one value too few.

    nmp-ilc run --iterations 1 --plant-command "python3 examples/plants/faulty.py 1235"   # exit 4
"""

import sys


def main():
    fault_at = int(sys.argv[1]) if len(sys.argv) > 1 else 1235
    hello = sys.stdin.readline().split()
    n = int(hello[3])
    print(" ".join(["0.0"] * n), flush=True)
    for sample, line in enumerate(sys.stdin, start=1):
        if line.startswith("bye"):
            return 0
        values = n - 1 if sample == fault_at else n
        print(" ".join(["0.0"] * values), flush=True)
    return 1


if __name__ == "__main__":
    sys.exit(main())
