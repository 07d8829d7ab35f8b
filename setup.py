"""Package layout: the top-level folders install under the ``fuzzycosim`` namespace.

``controllers/``, ``fmus/``, ``orchestrator/`` and ``systems/`` keep their place in the
repository and become ``fuzzycosim.controllers``, ``fuzzycosim.fmus``, ... in an install;
the rest of the metadata is in ``pyproject.toml``.
"""

from setuptools import find_packages, setup

MAPPED = ("controllers", "fmus", "orchestrator", "systems")

packages = ["fuzzycosim"]
package_dir = {"fuzzycosim": "fuzzycosim"}
for top in MAPPED:
    package_dir[f"fuzzycosim.{top}"] = top
    packages += [f"fuzzycosim.{p}" for p in find_packages(include=[top, f"{top}.*"])]

setup(packages=packages, package_dir=package_dir)
