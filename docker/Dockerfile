# Delineate: the CLI and the HTTP service in one slim, non-root image.
#   docker build -f docker/Dockerfile -t delineate .
#   docker run --rm -p 8000:8000 -e DELINEATE_API_KEYS=change-me delineate     (API + 2 workers, SQLite)
#   docker run --rm -v $PWD:/work delineate delineate synth /work/scene
#   docker compose -f docker/compose.yaml up                                   (API, Dask, PostgreSQL)
FROM python:3.11-slim AS build
ENV PIP_NO_CACHE_DIR=1 PIP_DISABLE_PIP_VERSION_CHECK=1
WORKDIR /src
COPY pyproject.toml README.md LICENSE ./
COPY core core
COPY app app
COPY schemas schemas
RUN python -m venv /opt/delineate && /opt/delineate/bin/pip install --upgrade pip \
    && /opt/delineate/bin/pip install .

FROM python:3.11-slim
# rasterio, pyogrio, OpenCV and psycopg wheels bundle GDAL, PROJ, libpq and their data: no system libraries.
RUN useradd --create-home --uid 10001 delineate \
    && mkdir -p /data /srv/delineate && chown delineate:delineate /data /srv/delineate
COPY --from=build /opt/delineate /opt/delineate
ENV PATH=/opt/delineate/bin:$PATH PYTHONUNBUFFERED=1 OMP_NUM_THREADS=1 \
    DELINEATE_DATA_DIR=/srv/delineate DELINEATE_DATA_ROOTS=/data
USER delineate
WORKDIR /home/delineate
VOLUME ["/srv/delineate"]
EXPOSE 8000
HEALTHCHECK --interval=30s --timeout=5s CMD python -c "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/health')"
# Without DELINEATE_API_KEYS the server binds loopback only (and says so): set keys to publish the port.
CMD ["delineate", "serve", "--host", "0.0.0.0", "--port", "8000"]
