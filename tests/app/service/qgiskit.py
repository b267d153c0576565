"""Helpers of the QGIS plugin's tests: Debian's QGIS found, a throwaway profile, ``qgis_process`` runs.

QGIS runs headless (``QT_QPA_PLATFORM=offscreen``) with its own Python (``/usr/bin/python3``
and python3-qgis), never the test's virtualenv: the plugin must work with what QGIS has.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import zipfile
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[3]
SYSTEM_PYTHON = "/usr/bin/python3"
#: variables of the test's environment QGIS must not see (its profile, the virtualenv, the server's)
OWN_SETTINGS = ("QGIS", "PYTHON", "VIRTUAL_ENV", "DELINEATE")

#: creates authentication configurations in the profile's authentication database, under the master
#: password of QGIS_AUTH_PASSWORD_FILE: Basic ones (the API key as the password) and, for arguments
#: "EsriToken:KEY", ESRI token ones (the key as the token); prints their ids by argument
MAKE_AUTHCFG = r"""
import json, os, sys
from qgis.core import QgsApplication, QgsAuthMethodConfig
app = QgsApplication([], False)
app.initQgis()
manager = QgsApplication.authManager()
if not manager.masterPasswordIsSet():
    with open(os.environ["QGIS_AUTH_PASSWORD_FILE"]) as fh:
        assert manager.setMasterPassword(fh.read().strip(), True), "cannot set the master password"
ids = {}
for arg in sys.argv[1:]:
    method, key = arg.split(":", 1) if arg.startswith("EsriToken:") else ("Basic", arg)
    config = QgsAuthMethodConfig(method)
    config.setName("Delineate " + key[:5])
    if method == "Basic":
        config.setConfig("username", "delineate")
        config.setConfig("password", key)
    else:
        config.setConfig("token", key)
    ok = manager.storeAuthenticationConfig(config)
    ok = ok[0] if isinstance(ok, tuple) else ok
    assert ok and config.id(), "cannot store the authentication configuration"
    ids[arg] = config.id()
print(json.dumps(ids))
app.exitQgis()
"""


def qgis_process_binary() -> str | None:
    """``qgis_process``; Debian's wrapper passes an option qgis_process refuses, so its ``.bin`` first."""
    found = shutil.which("qgis_process")
    if found and os.path.exists(found + ".bin"):
        return found + ".bin"
    return found or shutil.which("qgis_process.bin")


def qgis_absent() -> bool:
    """Whether QGIS is not installed at all: neither ``qgis_process`` nor python3-qgis is there."""
    return qgis_process_binary() is None and not os.path.exists("/usr/lib/python3/dist-packages/qgis")


def qgis_python_ok() -> bool:
    """Whether QGIS's Python bindings import in the system Python."""
    if not os.path.exists(SYSTEM_PYTHON):
        return False
    run = subprocess.run([SYSTEM_PYTHON, "-c", "import qgis.core"], capture_output=True, timeout=60)
    return run.returncode == 0


class Profile:
    """A throwaway QGIS configuration folder with the plugin installed from its zip."""

    def __init__(self, root: Path, binary: str) -> None:
        self.root, self.binary = root, binary
        self.plugins = root / "profiles" / "default" / "python" / "plugins"
        (root / "home").mkdir(parents=True, exist_ok=True)
        (root / "home").chmod(0o700)
        (root / "tmp").mkdir(exist_ok=True)  # QGIS's temporary folders, inside the test's own
        self.good = self.wrong = ""  # authcfg ids of the server's key and of a key it does not know
        self.password_file = root / "master-password"
        self.password_file.write_text("throwaway-master-password\n")
        self.password_file.chmod(0o600)
        self.env = {
            **{k: v for k, v in os.environ.items() if not k.startswith(OWN_SETTINGS)},
            "QT_QPA_PLATFORM": "offscreen",
            "QGIS_CUSTOM_CONFIG_PATH": str(root),
            "QGIS_AUTH_PASSWORD_FILE": str(self.password_file),
            "HOME": str(root / "home"),
            "XDG_RUNTIME_DIR": str(root / "home"),
            "TMPDIR": str(root / "tmp"),
            "PATH": "/usr/bin:/bin",
        }

    def install(self, zip_path: Path) -> None:
        """Unpack the plugin's zip into the profile, as "Install from ZIP" does, and enable it."""
        self.plugins.mkdir(parents=True, exist_ok=True)
        with zipfile.ZipFile(zip_path) as zf:
            zf.extractall(self.plugins)
        run = self.qgis_process("plugins", "enable", "delineate_qgis")
        assert run.returncode == 0, run.stdout + run.stderr

    def authcfg(self, *keys: str) -> dict[str, str]:
        """Authentication configurations holding `keys` (``EsriToken:KEY``: an ESRI token one), ids by key."""
        run = subprocess.run([SYSTEM_PYTHON, "-c", MAKE_AUTHCFG, *keys], capture_output=True, text=True,
                             env=self.env, timeout=120)
        assert run.returncode == 0, run.stderr
        return dict(json.loads(run.stdout.strip().splitlines()[-1]))

    def qgis_process(self, *args: str, timeout: float = 300,
                     env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
        """``qgis_process ARGS`` with the profile, headless (`env`: variables added to the profile's)."""
        return subprocess.run([self.binary, *args], capture_output=True, text=True,
                              env={**self.env, **(env or {})}, timeout=timeout, cwd=self.root)

    def run(self, algorithm: str, env: dict[str, str] | None = None,
            **params: Any) -> subprocess.CompletedProcess[str]:
        """``qgis_process --json run ALGORITHM -- NAME=VALUE ...`` (`env` as for :meth:`qgis_process`)."""
        args = [f"{name}={value}" for name, value in params.items()]
        return self.qgis_process("--json", "run", algorithm, "--", *args, env=env)

    def python(self, script: str, *args: str, timeout: float = 300,
               env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
        """`script` in QGIS's Python, with the profile and the installed plugin importable (`env` as for
        :meth:`qgis_process`)."""
        env = {**self.env, **(env or {}), "PYTHONPATH": f"{self.plugins}:/usr/share/qgis/python/plugins"}
        return subprocess.run([SYSTEM_PYTHON, "-c", script, *args], capture_output=True, text=True, env=env,
                              timeout=timeout, cwd=self.root)


def finished(run: subprocess.CompletedProcess[str]) -> dict[str, Any]:
    """The document a successful ``qgis_process --json run`` prints: ``results``, ``log`` (its messages)."""
    assert run.returncode == 0, f"qgis_process exited {run.returncode}:\n{run.stdout}\n{run.stderr}"
    return dict(json.loads(run.stdout))


def results_of(run: subprocess.CompletedProcess[str]) -> dict[str, Any]:
    """The ``results`` of a successful ``qgis_process --json run``."""
    return dict(finished(run)["results"])


def read_layer(path: Path) -> tuple[list[str], list[Any], list[list[Any]]]:
    """A vector file as (field names, shapely geometries, attribute rows), in feature order."""
    import pyogrio.raw
    import shapely

    meta, _, wkb, columns = pyogrio.raw.read(path)
    geoms = list(shapely.from_wkb(wkb)) if wkb is not None else []
    names = list(meta["fields"])
    rows = [[(c[i].item() if hasattr(c[i], "item") else c[i]) for c in columns] for i in range(len(geoms))]
    return names, geoms, rows
