"""The Typed3 test FMU (FMI 3.0, C): arrays, Float64/Int32/Int64-enumeration/Boolean/String,
termination through ``fmi3DoStep``'s flag, no state support; its wide variant also has
Int64 and UInt64 parameters and a Binary output and input."""

from __future__ import annotations

import re
import shutil
import subprocess
import zipfile
from pathlib import Path

import fmpy

__all__ = ["build_typed3", "fmi3_stubs"]

HERE = Path(__file__).resolve().parent
INCLUDE = Path(fmpy.__file__).parent / "c-code"
_RETURNS = {"fmi3Status": "return fmi3Error;", "fmi3Instance": "return NULL;", "void": ""}


def fmi3_stubs(implemented: set[str]) -> str:
    """C definitions of every FMI 3.0 function of ``fmi3FunctionTypes.h`` that is not in
    ``implemented``, each returning ``fmi3Error`` (a host binds all of them)."""
    header = (INCLUDE / "fmi3FunctionTypes.h").read_text()
    out = ['#include "fmi3Functions.h"', ""]
    for ret, name, params in re.findall(r"typedef\s+(\w+)\s+(fmi3\w+)TYPE\s*\(([^;]*?)\);", header, re.S):
        if name in implemented:
            continue
        if ret not in _RETURNS:
            raise ValueError(f"no stub for {name} returning {ret}")
        out.append(f"{ret} {name}({' '.join(params.split())}) {{ {_RETURNS[ret]} }}")
    return "\n".join(out) + "\n"


#: the wide variant's extra variables (``typed3.c``, value references 14 to 17)
WIDE_VARIABLES = """
    <Int64 name="big" valueReference="14" causality="parameter" variability="fixed" start="0"/>
    <UInt64 name="ubig" valueReference="15" causality="parameter" variability="fixed" start="0"/>
    <Binary name="blob" valueReference="16" causality="output" variability="discrete"/>
    <Binary name="blob_in" valueReference="17" causality="input" variability="discrete">
      <Start value=""/>
    </Binary>
  </ModelVariables>"""
WIDE_OUTPUTS = ('<Output valueReference="16" dependencies=""/>\n'
                '    <InitialUnknown valueReference="16" dependencies=""/>\n    <InitialUnknown valueReference="2"')


def build_typed3(out_dir: Path, wide: bool = False) -> Path:
    """Compile ``typed3.c`` (and the stubs) with gcc and pack ``Typed3.fmu`` (``wide``:
    ``Typed3Wide.fmu``, the same library with the variables of :data:`WIDE_VARIABLES`);
    return its path."""
    if shutil.which("gcc") is None:
        raise RuntimeError("gcc is not installed")
    out_dir.mkdir(parents=True, exist_ok=True)
    source = (HERE / "typed3.c").read_text()
    implemented = set(re.findall(r"^\S[^\n(]*?\b(fmi3\w+)\(", source, re.M))
    stubs = out_dir / "stubs.c"
    stubs.write_text(fmi3_stubs(implemented))
    so = out_dir / "Typed3.so"
    subprocess.run(["gcc", "-shared", "-fPIC", "-O1", "-Wall", "-Werror", f"-I{INCLUDE}", "-o", str(so),
                    str(HERE / "typed3.c"), str(stubs)], check=True)
    fmu = out_dir / ("Typed3Wide.fmu" if wide else "Typed3.fmu")
    md = (HERE / "modelDescription.xml").read_text()
    if wide:
        md = md.replace("\n  </ModelVariables>", WIDE_VARIABLES, 1)
        md = md.replace('<InitialUnknown valueReference="2"', WIDE_OUTPUTS, 1)
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("modelDescription.xml", md)
        zf.write(so, "binaries/x86_64-linux/Typed3.so")
    return fmu
