"""A small parameter sweep on Dask: the pendulum's pole mass at three values, FFB controller.

    python examples/sweep_mass.py [STOP]
"""

import sys
from pathlib import Path

from fuzzycosim.sweep import SweepSpec, parse_range, read_table, run_sweep


def main() -> None:
    stop = float(sys.argv[1]) if len(sys.argv) > 1 else 5.0
    spec = SweepSpec(systems=("pendulum-ffb",), params=(parse_range("plant.m=0.08:0.12:3"),), stop=stop)
    out = Path("runs") / "sweeps" / "example-mass"
    run_sweep(spec, out, workers=2, progress=False)
    for row in read_table(out):
        print(f"m = {row['plant.m']:.3f} kg: {row['status']}, max |u| = {row['max_abs_control']:.4g} N")


if __name__ == "__main__":  # Dask's worker processes import this file again
    main()
