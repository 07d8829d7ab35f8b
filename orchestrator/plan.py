"""``fuzzycosim plan``: the schedule of a system, explained.

For every base step: which components step, in what order, with which step; for every
connection: whether the consumer reads the value of the current communication point
(the source stepped before it in this base step) or of the previous one, and what that
means for the loop (a zero-order hold for inputs without direct feedthrough, one step
of delay for inputs with direct feedthrough).
"""

from __future__ import annotations

from pathlib import Path

from .algorithm import Schedule
from .binding import BoundSystem, bind
from .errors import ConfigurationError
from .execution import to_ns
from .structure import SystemStructure

__all__ = ["explain_schedule", "schedule_of"]


def schedule_of(system: SystemStructure | BoundSystem, fmu_dir: Path, algorithm: str | None = None,
                break_loops: bool = False) -> Schedule:
    """The schedule a run of ``system`` steps by (the same binding and algorithm as :class:`Execution`)."""
    return bind(system, fmu_dir).schedule(algorithm, break_loops=break_loops)


def explain_schedule(
    system: SystemStructure | BoundSystem,
    fmu_dir: Path,
    *,
    algorithm: str | None = None,
    step_size: float | None = None,
    stop_time: float | None = None,
    break_loops: bool = False,
) -> str:
    """Human-readable schedule of a system (components, order, delays, decimation).

    Raises
    ------
    ConfigurationError
        Without a base step (an SSD that names none and no ``step_size``).
    """
    bound = bind(system, fmu_dir)
    system = bound.system
    algorithm = algorithm or system.study.algorithm
    h = step_size or system.step_size
    stop = stop_time or system.stop_time
    if not (h and h > 0):
        raise ConfigurationError(f"system {system.name} names no base step; give one (--step)")
    schedule = bound.schedule(algorithm, break_loops=break_loops)
    order = schedule.order
    start = system.start_time
    n_steps = (to_ns(stop, "stop time") - to_ns(start, "start time")) // to_ns(h, "step size")
    span = f"start {start:g} s, stop {stop:g} s" if start else f"stop {stop:g} s"
    lines = [
        f"System {system.name}: base step {h:g} s, {span} ({n_steps} base steps), "
        f"algorithm {algorithm}",
        "",
        "Components, in stepping order:",
    ]
    width = max(len(n) for n in system.components)
    for i, name in enumerate(order, 1):
        comp = system.components[name]
        model = bound.images[name].md.modelName
        kind = "direct feedthrough" if schedule.feedthrough[name] else "no direct feedthrough"
        lines.append(
            f"  {i}. {name:<{width}}  {model:<20} steps every {comp.decimation} base step(s) "
            f"(h = {comp.decimation * h:g} s), {kind}"
        )
    lines += ["", "Connections (what the consumer reads when it steps from t to t + h):"]
    cw = max((len(c.source) + len(c.target) for c in system.connections), default=0) + 4
    for t in schedule.timing(system.connections):
        if t.reads_current:
            what = "same step: the value at t + h (the source stepped first in this base step)"
        elif t.feedthrough:
            what = "previous step: the value at t -> ONE STEP OF DELAY (input has direct feedthrough)"
        else:
            what = "previous step: the value at t, held over [t, t + h] (zero-order hold)"
        arrow = f"{t.source} -> {t.target}"
        lines.append(f"  {arrow:<{cw}} {what}")
    loose = bound.unconnected_inputs()
    if loose:
        lines += ["", "Unconnected inputs (each holds its start value for the whole run; --set or a scenario "
                      "changes it):"]
        iw = max(len(r) for r in loose)
        lines += [f"  {ref:<{iw}}  = {value}  ({where})" for ref, (value, where) in loose.items()]
    cycle = schedule.period
    lines += ["", f"One schedule cycle ({cycle} base step(s), repeats every {cycle * h:g} s):"]
    for k in range(min(cycle, 12)):
        mode = "then" if algorithm == "gauss-seidel" else "in parallel with"
        lines.append(f"  base step n = {k} (mod {cycle}): "
                     + f" {mode} ".join(f"{n}.doStep" for n in schedule.due(k)))
        if algorithm == "jacobi":
            lines[-1] += "  (inputs set from the outputs at t, before any step)"
    if cycle > 12:
        lines.append(f"  ... ({cycle - 12} more)")
    return "\n".join(lines)
