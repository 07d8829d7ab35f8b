"""The Typed test FMU (C): a variable of every FMI 2.0 type, termination, no state support."""

from __future__ import annotations

import shutil
import subprocess
import zipfile
from pathlib import Path

import fmpy

__all__ = ["build_typed"]

HERE = Path(__file__).resolve().parent


def build_typed(out_dir: Path) -> Path:
    """Compile ``typed.c`` with gcc and pack ``Typed.fmu`` into ``out_dir``; return its path."""
    if shutil.which("gcc") is None:
        raise RuntimeError("gcc is not installed")
    out_dir.mkdir(parents=True, exist_ok=True)
    so = out_dir / "Typed.so"
    include = Path(fmpy.__file__).parent / "c-code"
    subprocess.run(["gcc", "-shared", "-fPIC", "-O1", "-Wall", "-Werror", f"-I{include}", "-o", str(so),
                    str(HERE / "typed.c")], check=True)
    fmu = out_dir / "Typed.fmu"
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.write(HERE / "modelDescription.xml", "modelDescription.xml")
        zf.write(so, "binaries/linux64/Typed.so")
    return fmu
