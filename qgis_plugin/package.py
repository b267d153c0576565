"""Build the plugin's zip for QGIS's "Install from ZIP" (``make qgis-plugin``).

The zip holds the package folder ``delineate_qgis/`` at its root (metadata.txt, icon.svg, the
code and the QML styles inside it), without caches; it is named after metadata.txt's version.
"""

from __future__ import annotations

import configparser
import sys
import zipfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
PACKAGE = HERE / "delineate_qgis"
REQUIRED = ("metadata.txt", "icon.svg", "__init__.py")


def version() -> str:
    """The plugin's version, from metadata.txt."""
    meta = configparser.ConfigParser()
    meta.read(PACKAGE / "metadata.txt", encoding="utf-8")
    return meta["general"]["version"]


def build(outdir: Path) -> Path:
    """Write ``outdir/delineate_qgis-VERSION.zip``; its path."""
    for name in REQUIRED:
        if not (PACKAGE / name).is_file():
            raise SystemExit(f"qgis_plugin: {PACKAGE / name} is missing")
    outdir.mkdir(parents=True, exist_ok=True)
    target = outdir / f"{PACKAGE.name}-{version()}.zip"
    partial = target.with_suffix(".zip.partial")
    with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as zf:
        for path in sorted(PACKAGE.rglob("*")):
            if path.is_dir() or "__pycache__" in path.parts or path.suffix in (".pyc", ".pyo"):
                continue
            zf.write(path, path.relative_to(HERE).as_posix())
    partial.replace(target)
    return target


if __name__ == "__main__":
    print(build(Path(sys.argv[1]) if len(sys.argv) > 1 else HERE.parent / "build"))
