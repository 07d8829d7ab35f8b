"""The no-op FMU pair of the orchestration benchmark (built on demand into build/bench)."""

from __future__ import annotations

from pathlib import Path

__all__ = ["build_noop", "noop_system"]

HERE = Path(__file__).resolve().parent


def build_noop(build_dir: Path, runtime: str = "fuzzycosim") -> Path:
    """Build ``NoOp.fmu`` into ``build_dir/bench/fmus`` (``bench/fmus-pythonfmu`` for pythonfmu's
    wrapper), incrementally; return the folder."""
    from fuzzycosim.fmus.builder import FmuSource, build_fmu

    from .model import NoOpSlave

    out = Path(build_dir) / "bench" / ("fmus" if runtime == "fuzzycosim" else f"fmus-{runtime}")
    build_fmu(FmuSource("noop", NoOpSlave, HERE), out, runtime=runtime)
    return out


def noop_system(build_dir: Path, stop: float, step: float = 1e-3, decimation: int = 1,
                record: bool = False) -> Path:
    """A YAML system of two NoOp FMUs in a loop (a.y -> b.x, b.y -> a.x); return its path."""
    path = Path(build_dir) / "bench" / f"noop-pair-{stop:g}-{decimation}.yaml"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(
        "name: noop-pair\n"
        "description: two no-op FMUs in a loop (orchestration benchmark)\n"
        f"stop_time: {stop!r}\nstep_size: {step!r}\nalgorithm: gauss-seidel\n"
        "components:\n  a: {fmu: NoOp, parameters: {}}\n  b: {fmu: NoOp, parameters: {}}\n"
        "connections:\n  - [a.y, b.x]\n  - [b.y, a.x]\n"
        f"record: {['*'] if record else []!r}\nrecord_decimation: {decimation}\n"
    )
    return path
