"""The package list, found from the tree (every other setting is in pyproject.toml).

The code is every folder of ``uavrl/`` (data-only folders such as the report's templates included,
so that setuptools ships their files as packages of their own); the configs are the top-level
``conf/`` tree, installed as ``uavrl.conf`` (the one source of the configs, read through
``pkg://uavrl.conf`` when installed).
"""

from __future__ import annotations

from setuptools import find_namespace_packages, setup

SKIP = ["*.__pycache__", "*.__pycache__.*", "*.egg-info", "*.egg-info.*"]


def packages() -> list[str]:
    """Every package of the wheel: ``uavrl`` and its folders, ``uavrl.conf`` and its groups."""
    code = find_namespace_packages(include=["uavrl", "uavrl.*"], exclude=SKIP)
    conf = ["uavrl.conf", *(f"uavrl.conf.{p}" for p in find_namespace_packages(where="conf", exclude=SKIP))]
    return sorted(code + conf)


if __name__ == "__main__":
    setup(packages=packages(), package_dir={"uavrl.conf": "conf"})
