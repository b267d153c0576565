"""Write the service's OpenAPI document to ``openapi.yaml`` (``make openapi``).

The document is generated from the FastAPI app, never written by hand; a test
fails when the committed file drifts from the app.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import yaml

from delineate.app.api import create_app

OPENAPI_YAML = Path(__file__).resolve().parents[1] / "openapi.yaml"


def openapi_document() -> dict[str, Any]:
    """The app's OpenAPI document with the release-dependent version held still."""
    doc = create_app().openapi()
    doc["info"]["version"] = "see /health"  # keep the file stable across releases
    return doc


def openapi_yaml() -> str:
    """The document as YAML, keys in the app's order."""
    return yaml.safe_dump(openapi_document(), sort_keys=False, allow_unicode=True, width=100)


def main(argv: list[str] | None = None) -> int:
    """Write (or with ``--check``, compare) openapi.yaml at the repository root."""
    args = sys.argv[1:] if argv is None else argv
    text = openapi_yaml()
    if "--check" in args:
        if not OPENAPI_YAML.exists() or OPENAPI_YAML.read_text() != text:
            print("openapi.yaml is out of date: run `make openapi`", file=sys.stderr)
            return 1
        return 0
    OPENAPI_YAML.write_text(text)
    print(f"wrote {OPENAPI_YAML}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
