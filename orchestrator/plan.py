"""``fuzzycosim plan``: the schedule of a system, explained.

For every base step: which components step, in what order, with which step; for every
connection: whether the consumer reads the value of the current communication point
(the source stepped before it in this base step) or of the previous one, and what that
means for the loop (a zero-order hold for inputs without direct feedthrough, one step
of delay for inputs with direct feedthrough).
"""

from __future__ import annotations

import math
from pathlib import Path

from .execution import _feedthrough_inputs, schedule_order, to_ns
from .fmu import load_image
from .structure import SystemStructure

__all__ = ["explain_schedule", "connection_delays"]


def connection_delays(
    system: SystemStructure, order: list[str], algorithm: str, step_index: int = 0
) -> list[tuple[str, str, bool]]:
    """``(source, target, reads_current)`` per connection at base step ``step_index``."""
    pos = {n: i for i, n in enumerate(order)}
    out = []
    for c in system.connections:
        src, dst = c.source_instance, c.target_instance
        src_steps = step_index % system.components[src].decimation == 0
        current = algorithm == "gauss-seidel" and src_steps and pos[src] < pos[dst]
        out.append((c.source, c.target, current))
    return out


def explain_schedule(
    system: SystemStructure,
    fmu_dir: Path,
    *,
    algorithm: str | None = None,
    step_size: float | None = None,
    stop_time: float | None = None,
) -> str:
    """Human-readable schedule of a system (components, order, delays, decimation)."""
    algorithm = algorithm or system.algorithm
    h = step_size or system.step_size
    stop = stop_time or system.stop_time
    images = {}
    for name, comp in system.components.items():
        images[name] = load_image(system.resolve_fmu(comp.fmu, fmu_dir))
    gs_order, feed = schedule_order(system, images)
    order = gs_order if algorithm == "gauss-seidel" else list(system.components)
    ft = {n: set().union(*_feedthrough_inputs(images[n]).values()) if _feedthrough_inputs(images[n])
          else set() for n in system.components}
    n_steps = to_ns(stop, "stop time") // to_ns(h, "step size")
    lines = [
        f"System {system.name}: base step {h:g} s, stop {stop:g} s ({n_steps} base steps), "
        f"algorithm {algorithm}",
        "",
        "Components, in stepping order:",
    ]
    width = max(len(n) for n in system.components)
    for i, name in enumerate(order, 1):
        comp = system.components[name]
        md = images[name].md
        kind = "direct feedthrough" if feed[name] else "no direct feedthrough"
        lines.append(
            f"  {i}. {name:<{width}}  {md.modelName:<20} steps every {comp.decimation} base step(s) "
            f"(h = {comp.decimation * h:g} s), {kind}"
        )
    lines += ["", "Connections (what the consumer reads when it steps from t to t + h):"]
    cw = max((len(c.source) + len(c.target) for c in system.connections), default=0) + 4
    for src, dst, current in connection_delays(system, order, algorithm):
        inst, _, var = dst.partition(".")
        has_ft = var in ft[inst]
        if current:
            what = "same step: the value at t + h (the source stepped first in this base step)"
        elif has_ft:
            what = "previous step: the value at t -> ONE STEP OF DELAY (input has direct feedthrough)"
        else:
            what = "previous step: the value at t, held over [t, t + h] (zero-order hold)"
        arrow = f"{src} -> {dst}"
        lines.append(f"  {arrow:<{cw}} {what}")
    decs = [c.decimation for c in system.components.values()]
    cycle = math.lcm(*decs)
    lines += ["", f"One schedule cycle ({cycle} base step(s), repeats every {cycle * h:g} s):"]
    for k in range(min(cycle, 12)):
        due = [n for n in order if k % system.components[n].decimation == 0]
        mode = "then" if algorithm == "gauss-seidel" else "in parallel with"
        lines.append(f"  base step n = {k} (mod {cycle}): " + f" {mode} ".join(f"{n}.doStep" for n in due))
        if algorithm == "jacobi":
            lines[-1] += "  (inputs set from the outputs at t, before any step)"
    if cycle > 12:
        lines.append(f"  ... ({cycle - 12} more)")
    return "\n".join(lines)
