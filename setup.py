"""Build configuration that pyproject.toml cannot state: the package list.

The packages under ``src/`` are found (a new subpackage needs no edit here), and the three
data-only subpackages that ``[tool.setuptools.package-dir]`` maps onto the top-level ``envs/``,
``maps/`` and ``policies/`` folders are added. Everything else lives in pyproject.toml.
"""

from setuptools import find_packages, setup

DATA_PACKAGES = ["gatherzoo.project_envs", "gatherzoo.project_maps", "gatherzoo.project_policies"]

setup(packages=[*find_packages("src"), *DATA_PACKAGES])
