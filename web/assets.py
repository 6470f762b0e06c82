"""The browser assets that ship with the package, and the URLs the server serves them at.

Every page the server sends (the API's documentation pages, the workbench, the 3D view)
loads its scripts, styles and icons from here, never from the internet: lab and robot
machines are often offline, and a page that fetches a CDN bundle is blank there.
"""

from __future__ import annotations

from pathlib import Path

STATIC_DIR = Path(__file__).resolve().parent / "static"
STATIC_URL = "/static"  # where the server mounts STATIC_DIR

SWAGGER_UI = "vendor/swagger-ui-5.36.0"  # swagger-ui-dist 5.36.0
REDOC = "vendor/redoc-2.5.4"  # redoc 2.5.4


def url(relative: str) -> str:
    """The URL of a file under ``STATIC_DIR``; a missing file is an error at start-up."""
    if not (STATIC_DIR / relative).is_file():
        raise FileNotFoundError(f"packaged asset missing: {STATIC_DIR / relative}")
    return f"{STATIC_URL}/{relative}"


def swagger_js() -> str:
    return url(f"{SWAGGER_UI}/swagger-ui-bundle.js")


def swagger_css() -> str:
    return url(f"{SWAGGER_UI}/swagger-ui.css")


def favicon() -> str:
    return url(f"{SWAGGER_UI}/favicon-32x32.png")


def redoc_js() -> str:
    return url(f"{REDOC}/redoc.standalone.js")
