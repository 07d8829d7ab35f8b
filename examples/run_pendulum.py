"""Run seed 001's pendulum with the FFB controller and print its metrics.

    python examples/run_pendulum.py [STOP]

Builds the FMUs and designs the gain on first use (in ./build), writes ./runs/pendulum-ffb.
"""

import sys

import fuzzycosim

stop = float(sys.argv[1]) if len(sys.argv) > 1 else 20.0
result = fuzzycosim.run("pendulum-ffb", stop=stop)
print(f"{result.system}: status {result.status}, {len(result.time)} samples, results in {result.out_dir}")
for name, metric in result.metrics.items():
    value = metric["value"]
    print(f"  {name:24s} {'-' if value is None else f'{value:.4g}'} {metric['unit']}")
angle = result["plant.angle"]
print(f"  final angle {angle[-1]:.4g} {result.units['plant.angle']}")
