#!/usr/bin/env bash
# The Debian packages the test suite uses, installed when missing.
#   scripts/system-packages.sh          install what is missing (root on Debian), else name it and fail
#   scripts/system-packages.sh --check  only say what is missing (exit 1 if anything is)
# Chromium and its WebDriver drive the viewer tests; PostgreSQL is the second job store the
# store tests run against (they start a throwaway server of their own on loopback); make and
# Python's venv build the project's .venv. GDAL 3.6 (Debian 12's) checks the GIS files as QGIS
# reads them: gdal-bin's ogrinfo, ogr2ogr and gdalinfo, python3-gdal's validate_gpkg.py. QGIS
# (qgis_process) and its Python bindings run the QGIS plugin's headless tests
# (tests/app/service/test_qgis_plugin.py). `make test` and .ci/run both call this script.
set -euo pipefail

GDAL_SAMPLES=/usr/lib/python3/dist-packages/osgeo_utils/samples
python=${PYTHON:-$(command -v python3.11 2>/dev/null || command -v python3 2>/dev/null || true)}

has_postgres() {
    command -v pg_ctl >/dev/null 2>&1 && return 0
    local d
    for d in /usr/lib/postgresql/*/bin; do [ -x "$d/pg_ctl" ] && return 0; done
    return 1
}

need=()
command -v make >/dev/null 2>&1 || need+=(make)
if [ -z "$python" ] || ! "$python" -c 'import sys; assert sys.version_info >= (3, 11)' 2>/dev/null; then
    need+=(python3 python3-venv)
elif ! "$python" -c 'import venv, ensurepip' 2>/dev/null; then
    need+=(python3-venv)
fi
has_postgres || need+=(postgresql)
command -v chromium >/dev/null 2>&1 || need+=(chromium)
command -v chromedriver >/dev/null 2>&1 || need+=(chromium-driver)
command -v ogr2ogr >/dev/null 2>&1 || need+=(gdal-bin)
[ -f "$GDAL_SAMPLES/validate_gpkg.py" ] || need+=(python3-gdal)
command -v qgis_process >/dev/null 2>&1 || need+=(qgis)
/usr/bin/python3 -c 'import qgis.core' >/dev/null 2>&1 || need+=(python3-qgis)

[ ${#need[@]} -eq 0 ] && exit 0
if [ "${1:-}" = "--check" ]; then
    echo "delineate: missing Debian packages: ${need[*]}" >&2
    exit 1
fi
if ! command -v apt-get >/dev/null 2>&1 || [ "$(id -u)" != 0 ]; then
    echo "delineate: the tests need the Debian packages ${need[*]}; install them as root" \
         "(sudo apt-get install ${need[*]}) or run 'sudo scripts/system-packages.sh'" >&2
    exit 1
fi
export DEBIAN_FRONTEND=noninteractive
echo "delineate: installing ${need[*]}" >&2
apt-get update -qq
apt-get install -y -qq "${need[@]}" >/dev/null
