"""What a sweep ships to its Dask workers: no shared checkout or file system needed.

The driver builds and designs once, then turns every system of a sweep into a
:class:`SystemBundle`: the system's structure (components, connections, parameter sets
with the designed gains merged in, metrics, recording) in which each component's FMU is
named by the SHA-256 of its bytes. The FMU bytes travel as scattered Dask data, one
object per distinct FMU (key ``fcs-fmu-<sha256>``), so each worker receives each FMU
once whatever the number of runs and systems that use it; a worker that joins later (a
replacement for one that died) fetches them from its peers. A worker writes each FMU
once into its own local directory (``<local directory>/fuzzycosim/fmus/<sha256>/``),
where the engine extracts it once per process (:func:`fuzzycosim.orchestrator.fmu.load_image`).

A worker needs only ``pip install fuzzycosim`` of the driver's version
(:func:`check_versions`; each run checks it again, for workers that join later). Runs
write into temporary folders under the worker's local directory, removed after each
run; what a run produces (its table row and, with trajectories, its files) travels back
to the driver as the task's result.

:func:`input_hashes` records what a sweep's table depends on besides its specification:
the bytes of the system files (and of every file they extend), the structure as loaded
(with the designed gains) and the build hash of every FMU; the sweep digest covers them,
so ``--resume`` after any of them changed is refused (:func:`describe_change`).
"""

from __future__ import annotations

import atexit
import copy
import hashlib
import json
import logging
import os
import shutil
import tempfile
import threading
import zipfile
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from importlib import metadata
from pathlib import Path
from typing import Any

from fuzzycosim.orchestrator.binding import bind
from fuzzycosim.orchestrator.errors import OrchestratorError
from fuzzycosim.orchestrator.structure import MAX_EXTENDS, SystemStructure, load_yaml

__all__ = [
    "ShippingError",
    "SystemBundle",
    "VersionMismatch",
    "bundle_system",
    "cache_root",
    "check_versions",
    "describe_change",
    "fmu_build_hash",
    "input_hashes",
    "installed_version",
    "materialize",
]

logger = logging.getLogger(__name__)

#: distribution whose version driver and workers must share
DISTRIBUTION = "fuzzycosim"


class ShippingError(OrchestratorError):
    """What a run needs could not be shipped to, or unpacked on, a worker."""


class VersionMismatch(ShippingError):  # noqa: N818 - reads as the condition it reports
    """A worker runs another version of fuzzycosim than the driver (or none)."""


def installed_version() -> str:
    """The installed version of fuzzycosim (``0+unknown`` from a bare checkout)."""
    try:
        return metadata.version(DISTRIBUTION)
    except metadata.PackageNotFoundError:
        return "0+unknown"


def check_versions(client: Any) -> dict[str, str]:
    """Check that every worker of ``client`` has the driver's version of fuzzycosim.

    The check runs :func:`importlib.metadata.version` on the workers (a standard-library
    function: it deserializes on a worker without fuzzycosim too).

    Returns
    -------
    dict
        Worker address -> version.

    Raises
    ------
    VersionMismatch
        One line naming the worker, its version (or that it has none) and the driver's.
    """
    mine = installed_version()
    found = client.run(metadata.version, DISTRIBUTION, on_error="return")
    out: dict[str, str] = {}
    for address, version in sorted(found.items()):
        if isinstance(version, BaseException):
            raise VersionMismatch(f"worker {address} has no fuzzycosim installed (this driver has {mine}); "
                                  f"install it there: pip install fuzzycosim=={mine}")
        if version != mine:
            raise VersionMismatch(f"worker {address} has fuzzycosim {version}, this driver has {mine}; "
                                  f"install the same version everywhere: pip install fuzzycosim=={mine}")
        out[address] = str(version)
    return out


# ---------------------------------------------------------------------- driver side
def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def fmu_build_hash(path: Path) -> str:
    """The FMU's build hash (``resources/build-hash.txt``, written by ``fuzzycosim build``:
    the content hash of everything the FMU is built from), else the SHA-256 of its bytes."""
    try:
        with zipfile.ZipFile(path) as zf:
            text = zf.read("resources/build-hash.txt").decode("ascii", "replace").strip()
            if text:
                return text
    except (KeyError, OSError, zipfile.BadZipFile):
        pass
    return _sha256(Path(path).read_bytes())


@dataclass(frozen=True)
class SystemBundle:
    """A system as a worker receives it.

    Attributes
    ----------
    key : str
        The system as the sweep names it (bundled name or path on the driver).
    structure : SystemStructure
        The loaded system, designed gains merged into the designed component's
        parameters and no design left to run.
    fmus : dict
        Component -> ``(sha256 of the FMU's bytes, file name)``.
    digest : str
        SHA-256 over the structure and the FMU hashes (the worker's cache key).
    """

    key: str
    structure: SystemStructure
    fmus: Mapping[str, tuple[str, str]]
    digest: str

    @property
    def shas(self) -> tuple[str, ...]:
        """The distinct FMU hashes the system needs, sorted."""
        return tuple(sorted({sha for sha, _ in self.fmus.values()}))


def _structure_record(system: SystemStructure) -> dict[str, Any]:
    """Everything of a loaded system that a run depends on, as plain data."""
    return {"structure": system.to_dict(), "record": list(system.study.record),
            "record_decimation": system.study.record_decimation, "metrics": [asdict(m) for m in system.study.metrics],
            "explicit": [c.explicit for c in system.connections]}


def bundle_system(key: str, system: SystemStructure, fmu_dir: Path,
                  design: Mapping[str, float] | None = None) -> tuple[SystemBundle, dict[str, bytes]]:
    """The bundle of one system and the bytes of its FMUs (by SHA-256).

    Parameters
    ----------
    key
        The system as the sweep names it.
    system
        The loaded system (not modified).
    fmu_dir
        Folder of the built FMUs (named components resolve there).
    design
        Designed gains ``{component.parameter: value}`` (:func:`fuzzycosim.app.design_overrides`).

    Raises
    ------
    ShippingError
        A component's FMU is missing.
    """
    shipped = copy.deepcopy(system)
    for ref, value in (design or {}).items():
        comp, _, var = ref.partition(".")
        shipped.components[comp].parameters[var] = float(value)
    shipped.study.design = None
    blobs: dict[str, bytes] = {}
    fmus: dict[str, tuple[str, str]] = {}
    bound = bind(system, fmu_dir)  # each FMU read once, connections checked, as for a run
    for name in system.components:
        path = bound.images[name].path
        try:
            data = path.read_bytes()
        except OSError as exc:
            raise ShippingError(f"system {system.name}: FMU {path} of {name} cannot be read "
                                f"({exc.strerror or exc})") from None
        sha = _sha256(data)
        blobs[sha] = data
        fmus[name] = (sha, path.name)
    record = {**_structure_record(shipped), "fmus": {k: v[0] for k, v in sorted(fmus.items())}}
    digest = _sha256(json.dumps(record, sort_keys=True, default=str).encode())
    return SystemBundle(key, shipped, fmus, digest), blobs


def _system_files(system: SystemStructure) -> list[Path]:
    """The file a system was loaded from and every file its ``extends:`` chain reads."""
    if system.source is None:
        return []
    files = [Path(system.source)]
    if files[0].suffix not in (".yaml", ".yml"):
        return files
    path = files[0]
    for _ in range(MAX_EXTENDS):
        data = load_yaml(path)
        if not isinstance(data, Mapping) or "extends" not in data:
            break
        ref = str(data["extends"])
        base = Path(ref) if Path(ref).suffix in (".yaml", ".yml") else Path(f"{ref}.yaml")
        path = base if base.is_absolute() else path.parent / base
        files.append(path)
    return files


def input_hashes(system: SystemStructure, fmu_dir: Path,
                 design: Mapping[str, float] | None = None) -> dict[str, Any]:
    """What a sweep's rows of ``system`` depend on besides the specification.

    Returns
    -------
    dict
        ``files`` (path -> SHA-256 of the system file and of every file it extends),
        ``structure`` (SHA-256 of the loaded structure with its designed gains) and
        ``fmus`` (FMU file name -> build hash, :func:`fmu_build_hash`).
    """
    files = {}
    for f in _system_files(system):
        try:
            files[str(f)] = _sha256(f.read_bytes())
        except OSError:
            files[str(f)] = "unreadable"
    record = {**_structure_record(system), "design": dict(sorted((design or {}).items()))}
    fmus = {}
    for comp in system.components.values():
        path = system.resolve_fmu(comp.fmu, fmu_dir)
        fmus[path.name] = fmu_build_hash(path) if path.exists() else "missing"
    return {"files": files, "structure": _sha256(json.dumps(record, sort_keys=True, default=str).encode()),
            "fmus": dict(sorted(fmus.items()))}


def describe_change(before: Mapping[str, Any] | None, after: Mapping[str, Any]) -> str:
    """What differs between two :func:`input_hashes` mappings of a sweep (system -> hashes),
    in a few words: ``system file systems/pendulum-ffb.yaml changed``."""
    if not before:
        return "the earlier sweep recorded no hashes of its system files and FMUs"
    for system, now in after.items():
        then = before.get(system)
        if then is None:
            return f"system {system} was not part of it"
        for path, sha in now["files"].items():
            if then.get("files", {}).get(path) != sha:
                return f"system file {path} changed"
        for name, sha in now["fmus"].items():
            if then.get("fmus", {}).get(name) != sha:
                return f"FMU {name} of {system} was rebuilt from other sources"
        if then.get("structure") != now["structure"]:
            return f"system {system} (or its designed gains) changed"
    return "its systems differ"


# ---------------------------------------------------------------------- worker side
_LOCK = threading.Lock()
_SYSTEMS: dict[tuple[str, str], SystemStructure] = {}
_PRIVATE_ROOT: list[Path] = []


def cache_root() -> Path:
    """Where this process keeps shipped FMUs and run folders: ``fuzzycosim/`` in the Dask
    worker's local directory (removed with the worker), else in a temporary folder of
    this process (removed at exit)."""
    try:
        from distributed import get_worker

        return Path(get_worker().local_directory) / "fuzzycosim"
    except (ImportError, ValueError):
        pass
    if not _PRIVATE_ROOT:
        root = Path(tempfile.mkdtemp(prefix="fcs-shipped-"))
        atexit.register(shutil.rmtree, root, ignore_errors=True)
        _PRIVATE_ROOT.append(root)
    return _PRIVATE_ROOT[0]


def _write_once(path: Path, data: bytes, sha: str) -> None:
    if path.exists() and path.stat().st_size == len(data):
        return
    if _sha256(data) != sha:
        raise ShippingError(f"FMU {path.name}: the bytes received do not match their hash {sha[:12]}")
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.part")
    tmp.write_bytes(data)
    os.replace(tmp, path)  # atomic: a concurrent reader sees the whole FMU or none


def materialize(bundle: SystemBundle, blobs: Mapping[str, bytes], root: Path | None = None) -> SystemStructure:
    """The bundle's system with each component's FMU as a file of this worker (written
    once per worker, the structure built once per process).

    Raises
    ------
    ShippingError
        An FMU's bytes are missing or do not match their hash, or cannot be written.
    """
    root = Path(root) if root is not None else cache_root()
    with _LOCK:
        cached = _SYSTEMS.get((bundle.digest, str(root)))
        if cached is not None and all(Path(c.fmu).exists() for c in cached.components.values()):
            return copy.deepcopy(cached)
        system = copy.deepcopy(bundle.structure)
        for name, (sha, file_name) in bundle.fmus.items():
            path = root / "fmus" / sha / file_name
            if sha not in blobs and not path.exists():
                raise ShippingError(f"system {system.name}: the FMU of {name} ({file_name}) did not arrive")
            try:
                if sha in blobs:
                    _write_once(path, blobs[sha], sha)
            except OSError as exc:
                raise ShippingError(f"cannot write {path} on this worker ({exc.strerror or exc})") from None
            system.components[name].fmu = str(path)
        _SYSTEMS[(bundle.digest, str(root))] = system
        logger.debug("system %s unpacked under %s", system.name, root)
        return copy.deepcopy(system)
