"""What produced a result: package and library versions, interpreter and host."""

from __future__ import annotations

import platform
import socket
from importlib import metadata


def _version(dist: str) -> str | None:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return None


def provenance() -> dict[str, str | None]:
    return {
        "package": "slimtube",
        "package_version": _version("slimtube"),
        "python": platform.python_version(),
        "numpy": _version("numpy"),
        "scipy": _version("scipy"),
        "numba": _version("numba"),
        "celery": _version("celery"),
        "hostname": socket.gethostname(),
    }
