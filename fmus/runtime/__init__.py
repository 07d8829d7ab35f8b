"""The project's own FMU runtime: a C layer over the Python slave classes, for FMI 2.0 and 3.0.

``runtime_core.h`` holds what does not depend on the FMI version (interpreter, instance,
logging, values, state); ``fmi2_runtime.c`` and ``fmi3_runtime.c`` include it and add the
entry points of their standard. Every FMU's binary (FMI 2.0: ``binaries/linux64/<Name>.so``,
``binaries/win64/<Name>.dll``; FMI 3.0: ``binaries/x86_64-linux/<Name>.so``,
``binaries/x86_64-windows/<Name>.dll``) is compiled from the C source of its FMI version
with the model identifier as its SONAME; the binary
has no link-time dependency on libpython. At run time it uses the host's interpreter
when the host is Python, and otherwise loads the libpython of the Python executable
named by the environment variable :data:`PYTHON_ENV`, else the one recorded in
``resources/runtime.cfg`` if it is still there, else that of the first Python on ``PATH``
that is at least :func:`python_requires` and imports the FMU's ``requirements.txt``.
See the header of ``runtime_core.h`` for the lifecycle, statuses, threads and logging,
and that of ``fmi3_runtime.c`` for how FMI 3.0 arrays map to the slave's scalar variables.

This module compiles the binaries (:func:`compile_binary`) and writes the metadata
(:func:`runtime_config`).
"""

from __future__ import annotations

import hashlib
import logging
import os
import shutil
import site
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path

__all__ = [
    "BOOTSTRAP",
    "PLATFORMS",
    "PYTHON_ENV",
    "RUNTIME_VERSION",
    "RuntimeBuildError",
    "compile_binary",
    "find_compiler",
    "fmi_headers",
    "interpreter_config",
    "python_requires",
    "runtime_config",
    "source_digest",
]

logger = logging.getLogger(__name__)

HERE = Path(__file__).resolve().parent
#: the C file compiled per FMI version
MAIN_SOURCES = {"2.0": HERE / "fmi2_runtime.c", "3.0": HERE / "fmi3_runtime.c"}
SOURCES = (*MAIN_SOURCES.values(), HERE / "runtime_core.h", HERE / "pyapi.h")
BOOTSTRAP = HERE / "bootstrap.py"
RUNTIME_VERSION = "1"
#: environment variable naming a Python executable whose interpreter a non-Python host uses
PYTHON_ENV = "FUZZYCOSIM_PYTHON"
#: FMI platform folder -> (compiler candidates, file suffix, extra flags)
PLATFORMS: dict[str, tuple[tuple[str, ...], str, tuple[str, ...]]] = {
    "linux64": (("cc", "gcc", "clang"), ".so", ("-fPIC", "-ldl", "-lpthread")),
    "win64": (("x86_64-w64-mingw32-gcc",), ".dll", ("-static-libgcc", "-s", "-Wl,--no-insert-timestamp")),
}


class RuntimeBuildError(RuntimeError):
    """The runtime cannot be compiled (no compiler, compiler error)."""


def fmi_headers() -> Path:
    """The FMI 2.0 and 3.0 headers that fmpy ships (``fmi2Functions.h``, ``fmi3Functions.h``
    and their includes)."""
    import fmpy

    path = Path(fmpy.__file__).resolve().parent / "c-code"
    for header, version in (("fmi2Functions.h", "2.0"), ("fmi3Functions.h", "3.0")):
        if not (path / header).exists():
            raise RuntimeBuildError(f"fmpy's FMI {version} headers are missing in {path}")
    return path


def source_digest() -> str:
    """Content hash of the runtime's C and Python sources and of this module (the compiler flags)."""
    h = hashlib.sha256(f"runtime {RUNTIME_VERSION}\n".encode())
    for f in (*SOURCES, BOOTSTRAP, Path(__file__)):
        h.update(f.name.encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()


def find_compiler(platform: str) -> str | None:
    """The C compiler for an FMI platform folder (``$CC`` first for linux64), or None."""
    candidates = PLATFORMS[platform][0]
    if platform == "linux64" and os.environ.get("CC"):
        candidates = (os.environ["CC"], *candidates)
    for cc in candidates:
        path = shutil.which(cc)
        if path:
            return path
    return None


def compile_binary(model_identifier: str, platform: str = "linux64", fmi_version: str = "2.0") -> bytes:
    """Compile the runtime as ``<model_identifier>.so`` (or ``.dll``) and return its bytes.

    Parameters
    ----------
    model_identifier : str
        The FMU's model identifier: file name and SONAME of the library.
    platform : str
        ``linux64`` (system C compiler) or ``win64`` (MinGW-w64 cross compiler).
    fmi_version : {"2.0", "3.0"}
        The FMI API the library exports.

    Raises
    ------
    RuntimeBuildError
        If there is no compiler for the platform or it fails.
    """
    if platform not in PLATFORMS:
        raise RuntimeBuildError(f"unknown platform {platform!r}; known: {sorted(PLATFORMS)}")
    if fmi_version not in MAIN_SOURCES:
        raise RuntimeBuildError(f"unknown FMI version {fmi_version!r}; known: {sorted(MAIN_SOURCES)}")
    cc = find_compiler(platform)
    _, suffix, extra = PLATFORMS[platform]
    if cc is None:
        if platform == "linux64":
            raise RuntimeBuildError(
                "no C compiler found (looked for $CC, cc, gcc, clang): install one (Debian: apt-get install gcc) "
                "or build with --runtime pythonfmu"
            )
        raise RuntimeBuildError(f"no compiler for {platform} (looked for {', '.join(PLATFORMS[platform][0])})")
    with tempfile.TemporaryDirectory(prefix="fcs_runtime_") as tmp:
        out = Path(tmp) / f"{model_identifier}{suffix}"
        cmd = [cc, "-std=c99", "-O2", "-shared", "-fvisibility=hidden", "-Wall", "-Wextra", "-Werror",
               "-Wno-unused-parameter", "-Wno-format-truncation", "-D_POSIX_C_SOURCE=200809L", "-D_GNU_SOURCE",
               f"-I{fmi_headers()}", f"-I{HERE}", "-o", out.name, str(MAIN_SOURCES[fmi_version])]
        if platform == "linux64":
            cmd += [f"-Wl,-soname,{out.name}", "-Wl,--no-undefined"]
        cmd += list(extra)
        # relative output name: nothing of the temporary folder's name enters the binary
        proc = subprocess.run(cmd, capture_output=True, text=True, check=False, cwd=tmp)
        if proc.returncode != 0:
            lines = proc.stderr.strip().splitlines() or ["(no output)"]
            first = next((ln for ln in lines if "error" in ln), lines[0])
            raise RuntimeBuildError(f"{Path(cc).name} failed to compile the FMU runtime for {platform}: {first}")
        logger.debug("compiled %s (FMI %s) for %s with %s", out.name, fmi_version, platform, cc)
        return out.read_bytes()


def _libpython() -> str:
    """Path of the running interpreter's shared libpython, or '' if it has none."""
    libdir = sysconfig.get_config_var("LIBDIR") or ""
    names = [sysconfig.get_config_var(k) for k in ("INSTSONAME", "LDLIBRARY")]
    for name in filter(None, names):
        for d in (libdir, os.path.join(sys.base_prefix, "lib"), sys.base_prefix):
            p = os.path.join(d, name)
            if os.path.isfile(p) and (p.endswith((".so", ".dll")) or ".so." in p):
                return p
    return ""


def python_requires() -> str:
    """The oldest Python (``"3.X"``) the FMUs' code runs on: the project's ``Requires-Python``
    (a non-Python host's runtime takes no older interpreter), ``"3.8"`` if it says none."""
    import importlib.metadata
    import re

    try:
        spec = importlib.metadata.metadata("fuzzycosim").get("Requires-Python") or ""
    except importlib.metadata.PackageNotFoundError:
        spec = ""
    m = re.search(r">=\s*(\d+)\.(\d+)", spec)
    return f"{m.group(1)}.{m.group(2)}" if m else "3.8"


def interpreter_config() -> dict[str, str]:
    """The running interpreter as a non-Python host must start it.

    Returns
    -------
    dict
        ``python_library`` (shared libpython, '' if this Python has none),
        ``python_home`` (``sys.base_prefix``: the standard library is found from it),
        ``python_path`` (the site-packages folders of this interpreter, a virtual
        environment's included, where the FMUs' requirements are installed),
        ``python_version``, ``python_requires`` (:func:`python_requires`).
    """
    paths = sysconfig.get_paths()
    dirs = [paths["purelib"], paths["platlib"], *site.getsitepackages()]
    existing = [str(Path(d).resolve()) for d in dirs if os.path.isdir(d)]
    return {
        "python_library": _libpython(),
        "python_home": sys.base_prefix,
        "python_path": os.pathsep.join(dict.fromkeys(existing)),
        "python_version": f"{sys.version_info.major}.{sys.version_info.minor}",
        "python_requires": python_requires(),
    }


def runtime_config(guid: str, entry: str, interpreter: dict[str, str]) -> bytes:
    """``resources/runtime.cfg``: what the C layer reads at instantiation (``guid`` is the
    FMI 2.0 GUID or the FMI 3.0 instantiation token)."""
    lines = [
        "# fuzzycosim FMU runtime configuration (key=value); the interpreter entries are used",
        f"# by non-Python hosts only, and ${PYTHON_ENV} (a Python executable) overrides them",
        f"runtime_version={RUNTIME_VERSION}",
        f"guid={guid}",
        f"entry={entry}",
        *(f"{k}={v}" for k, v in interpreter.items()),
    ]
    return ("\n".join(lines) + "\n").encode("utf-8")
