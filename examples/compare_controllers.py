"""FFB against FB on seed 001's pendulum (Fig. 4): RMS tracking error over the second half.

    python examples/compare_controllers.py [STOP]
"""

import sys

import numpy as np

import fuzzycosim

stop = float(sys.argv[1]) if len(sys.argv) > 1 else 20.0
rms = {}
for name in ("pendulum-ffb", "pendulum-fb"):
    r = fuzzycosim.run(name, stop=stop)
    late = r.time >= stop / 2
    rms[name] = float(np.sqrt(np.mean(r["controller.e[1]"][late] ** 2)))
    print(f"{name:14s} RMS e over [{stop / 2:g}, {stop:g}] s: {rms[name]:.4g} {r.units['controller.e[1]']}")
print(f"FFB / FB = {rms['pendulum-ffb'] / rms['pendulum-fb']:.3f}")
