"""Package layout: one importable name, ``lazytamp``, over the repository's top-level folders.

``planner/`` installs as ``lazytamp.planner``, ``domains/`` as ``lazytamp.domains``, and so on
(``lazytamp`` itself is a namespace package without a folder).  The folders stay at the top of
the repository, while generic names such as ``server``, ``web`` or ``db`` can no longer clash
with other installed packages.  Everything else (metadata, dependencies, package data) is in
``pyproject.toml``; this file only computes the package list, which a static table cannot
prefix.
"""

from setuptools import find_packages, setup

FOLDERS = ("planner", "domains", "db", "server", "web")

setup(
    packages=[
        f"lazytamp.{name}" for name in find_packages(include=[f"{folder}*" for folder in FOLDERS])
    ],
    package_dir={f"lazytamp.{folder}": folder for folder in FOLDERS},
)
