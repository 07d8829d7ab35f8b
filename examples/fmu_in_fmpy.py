"""Use one of the project's FMUs on its own in fmpy: the pendulum plant, open loop.

    python examples/fmu_in_fmpy.py

Builds the FMUs into ./build/fmus on first use.
"""

from fmpy import simulate_fmu

from fuzzycosim.app import Workspace, ensure_built

ws = Workspace.at()
ensure_built(ws.fmus)
result = simulate_fmu(str(ws.fmus / "InvertedPendulum.fmu"), stop_time=0.5, step_size=1e-3,
                      start_values={"angle0": 0.05}, output=["angle", "angular_velocity"])
print(f"angle after 0.5 s with no force: {result['angle'][-1]:.5f} rad")
