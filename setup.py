"""Packages are listed here because ``plugins/`` installs under the import name ``aecnav_plugins``;
everything else is in pyproject.toml."""

from setuptools import find_packages, setup

setup(
    packages=find_packages(include=["aecnav_cli", "aecnav_cli.*"])
    + ["aecnav_plugins"]
    + [f"aecnav_plugins.{name}" for name in find_packages("plugins")],
)
