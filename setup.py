"""Package layout: the top-level folders install under the ``fuzzycosim`` namespace.

``controllers/``, ``fmus/``, ``orchestrator/`` and ``systems/`` keep their place in the
repository and become ``fuzzycosim.controllers``, ``fuzzycosim.fmus``, ... in an install;
the rest of the metadata is in ``pyproject.toml``.

``orchestrator/_stepper.c`` is the master's stepping loop in C (an optional extension: when
no compiler is there, the install goes on and the orchestrator uses its Python loop).
"""

import sys

from setuptools import Extension, find_packages, setup

MAPPED = ("controllers", "fmus", "orchestrator", "systems")

packages = ["fuzzycosim"]
package_dir = {"fuzzycosim": "fuzzycosim"}
for top in MAPPED:
    package_dir[f"fuzzycosim.{top}"] = top
    packages += [f"fuzzycosim.{p}" for p in find_packages(include=[top, f"{top}.*"])]

stepper = Extension(
    "fuzzycosim.orchestrator._stepper",
    sources=["orchestrator/_stepper.c"],
    # the loop's products and sums as written (no fused multiply-add): equal to numpy's
    extra_compile_args=["-O2", "-ffp-contract=off"] if not sys.platform.startswith("win") else ["/fp:precise"],
    optional=True,
)

setup(packages=packages, package_dir=package_dir, ext_modules=[stepper])
