"""The fixed-step master algorithm: one schedule of a system, used by stepping and ``plan``.

:class:`FixedStepAlgorithm` (Gauss-Seidel or Jacobi, like libcosim's fixed-step
algorithm) turns a system and its model descriptions into a :class:`Schedule`: the
stepping order, each component's decimation and direct feedthrough, which components
are due at each base step, and for each connection whether the consumer reads the value
of the current communication point or of the previous one. :class:`~.execution.Execution`
steps by it and :func:`~.plan.explain_schedule` explains it, so what ``plan`` prints is
what the run does.
"""

from __future__ import annotations

import heapq
import logging
import math
from collections.abc import Mapping
from dataclasses import dataclass

from .errors import AlgebraicLoopError, ConfigurationError
from .fmu import FmuImage
from .structure import Connection, SystemStructure

__all__ = ["ALGORITHMS", "ConnectionTiming", "FixedStepAlgorithm", "Schedule", "schedule_order"]

logger = logging.getLogger(__name__)

ALGORITHMS = ("gauss-seidel", "jacobi")


@dataclass(frozen=True)
class ConnectionTiming:
    """What the consumer of a connection reads when it steps from t to t + h.

    Attributes
    ----------
    source, target : str
        ``instance.variable`` of both ends.
    reads_current : bool
        True: the value at t + h (the source stepped before it in this base step);
        False: the value at t.
    feedthrough : bool
        The target input has direct feedthrough to an output of its component (reading
        the previous value is then one step of delay in the loop, not a hold).
    """

    source: str
    target: str
    reads_current: bool
    feedthrough: bool


@dataclass(frozen=True)
class Schedule:
    """The stepping of a system under a fixed-step algorithm.

    Attributes
    ----------
    algorithm : {"gauss-seidel", "jacobi"}
    order : tuple of str
        Components in stepping order (Jacobi: declaration order; all read the outputs of t).
    decimation : dict
        Base steps per communication step, per component.
    feedthrough : dict
        Per component, whether any input has direct feedthrough to an output.
    feedthrough_inputs : dict
        Per component, the inputs with direct feedthrough.
    period : int
        Base steps after which the pattern of due components repeats (lcm of decimations).
    init_order : tuple of str
        Dependency order of the initial outputs (Gauss-Seidel's, whatever the algorithm).
    loop_variables : tuple of str
        The variables of an algebraic loop that was broken (empty if none).
    """

    algorithm: str
    order: tuple[str, ...]
    decimation: Mapping[str, int]
    feedthrough: Mapping[str, bool]
    feedthrough_inputs: Mapping[str, frozenset[str]]
    period: int
    init_order: tuple[str, ...] = ()
    loop_variables: tuple[str, ...] = ()

    def due(self, step_index: int) -> list[str]:
        """Components that step at base step ``step_index``, in stepping order."""
        return [n for n in self.order if step_index % self.decimation[n] == 0]

    def timing(self, connections: list[Connection], step_index: int = 0) -> list[ConnectionTiming]:
        """What each connection's consumer reads at base step ``step_index``."""
        pos = {n: i for i, n in enumerate(self.order)}
        out = []
        for c in connections:
            src, dst = c.source_instance, c.target_instance
            src_steps = step_index % self.decimation[src] == 0
            current = self.algorithm == "gauss-seidel" and src_steps and pos[src] < pos[dst]
            out.append(ConnectionTiming(c.source, c.target, current,
                                        c.target_variable in self.feedthrough_inputs[dst]))
        return out


class FixedStepAlgorithm:
    """Gauss-Seidel or Jacobi stepping at a fixed base step.

    Parameters
    ----------
    kind : {"gauss-seidel", "jacobi"}
    break_loops : bool
        If feedthrough connections form a cycle, break it at the first declared component
        of the cycle (its inputs from the cycle read the previous step) instead of raising.

    Raises
    ------
    ConfigurationError
        For an unknown kind.
    """

    def __init__(self, kind: str = "gauss-seidel", *, break_loops: bool = False) -> None:
        if kind not in ALGORITHMS:
            raise ConfigurationError(f"algorithm {kind!r} is not 'gauss-seidel' or 'jacobi'")
        self.kind = kind
        self.break_loops = break_loops

    def schedule(self, system: SystemStructure, images: Mapping[str, FmuImage]) -> Schedule:
        """The schedule of ``system`` whose components' FMUs are ``images`` (by component).

        Raises
        ------
        AlgebraicLoopError
            Feedthrough connections form a cycle and ``break_loops`` is false (under
            Jacobi too: the initial outputs are computed in dependency order).
        """
        loop: list[str] = []
        try:
            order, feed = schedule_order(system, images)
        except AlgebraicLoopError as exc:
            loop = exc.variables
            if not self.break_loops:
                raise
            order, feed = schedule_order(system, images, break_loops=True)
        init_order = tuple(order)
        if self.kind == "jacobi":
            order = list(system.components)
        ft = {n: frozenset().union(*deps.values()) if (deps := _feedthrough_inputs(images[n])) else frozenset()
              for n in system.components}
        decimation = {n: c.decimation for n, c in system.components.items()}
        return Schedule(self.kind, tuple(order), decimation, feed, ft, math.lcm(*decimation.values()),
                        init_order, tuple(loop))


def _feedthrough_inputs(image: FmuImage) -> dict[str, set[str]]:
    """For each output name, the input names it depends on directly."""
    return image.feedthrough()


def schedule_order(
    system: SystemStructure, images: Mapping[str, FmuImage], *, break_loops: bool = False
) -> tuple[list[str], dict[str, bool]]:
    """Gauss-Seidel order of the components and, per component, whether it has feedthrough.

    Parameters
    ----------
    break_loops : bool
        If the feedthrough connections form a cycle, break it at the first declared
        component of the cycle (its inputs from the cycle then read the previous step's
        values) instead of raising.

    Raises
    ------
    AlgebraicLoopError
        If feedthrough connections form a cycle (and ``break_loops`` is false); lists
        the variables on it.
    """
    ft_inputs: dict[str, set[str]] = {}
    for name in system.components:
        deps = _feedthrough_inputs(images[name])
        ft_inputs[name] = set().union(*deps.values()) if deps else set()
    edges: dict[str, list[tuple[str, str, str]]] = {n: [] for n in system.components}
    for c in system.connections:
        if c.target_variable in ft_inputs[c.target_instance]:
            edges[c.source_instance].append((c.target_instance, c.source, c.target))
    feed = {n: bool(ft_inputs[n]) for n in system.components}
    has_inputs = {n: False for n in system.components}
    for c in system.connections:
        has_inputs[c.target_instance] = True
    indeg = {n: 0 for n in system.components}
    for outs in edges.values():
        for dst, _, _ in outs:
            indeg[dst] += 1
    declared = list(system.components)
    rank = {n: (feed[n], not has_inputs[n], i) for i, n in enumerate(declared)}
    order: list[str] = []
    placed: set[str] = set()
    ready = [rank[n] + (n,) for n in declared if indeg[n] == 0]
    heapq.heapify(ready)
    pending = iter(declared)  # for breaking loops: the first declared component not placed
    while len(order) < len(declared):
        if not ready:
            first = next(n for n in pending if n not in placed)
            if not break_loops:
                remaining = [n for n in declared if n not in placed]
                raise AlgebraicLoopError(_find_cycle(edges, remaining))
            heapq.heappush(ready, rank[first] + (first,))
            logger.warning("algebraic loop broken at %s: its inputs from the loop read the "
                           "previous step", first)
        n = heapq.heappop(ready)[-1]
        if n in placed:
            continue
        order.append(n)
        placed.add(n)
        for dst, _, _ in edges[n]:
            indeg[dst] -= 1
            if indeg[dst] == 0 and dst not in placed:
                heapq.heappush(ready, rank[dst] + (dst,))
    return order, feed


def _find_cycle(edges: dict[str, list[tuple[str, str, str]]], nodes: list[str]) -> list[str]:
    remaining = set(nodes)
    start = nodes[0]
    path: list[tuple[str, str, str]] = []
    seen: dict[str, int] = {}
    node = start
    while node not in seen:
        seen[node] = len(path)
        nxt = next((e for e in edges[node] if e[0] in remaining), None)
        if nxt is None:
            break
        path.append(nxt)
        node = nxt[0]
    loop = path[seen.get(node, 0):]
    names: list[str] = []
    for _, src, dst in loop:
        names.extend([src, dst])
    return names or nodes
