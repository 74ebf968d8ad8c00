"""Build configuration that pyproject.toml cannot state: the package list.

The packages under ``src/`` are found (a new subpackage needs no edit here), and the two
data-only subpackages that ``[tool.setuptools.package-dir]`` maps onto the top-level ``envs/``
and ``maps/`` folders are added. Everything else lives in pyproject.toml.
"""

from setuptools import find_packages, setup

setup(packages=[*find_packages("src"), "gatherzoo.project_envs", "gatherzoo.project_maps"])
