# Delineate: the CLI and the HTTP service in one slim, non-root image.
#   docker build -f docker/Dockerfile -t delineate .
#   docker run --rm -p 8000:8000 delineate            (the API; `delineate serve` once issue 5 lands)
#   docker run --rm -v $PWD:/work delineate delineate synth /work/scene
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
# rasterio, pyogrio and OpenCV wheels bundle GDAL, PROJ and their data; no system GDAL needed.
RUN useradd --create-home --uid 10001 delineate
COPY --from=build /opt/delineate /opt/delineate
ENV PATH=/opt/delineate/bin:$PATH PYTHONUNBUFFERED=1 OMP_NUM_THREADS=1 \
    DELINEATE_DATA_DIR=/home/delineate/data
USER delineate
WORKDIR /home/delineate
EXPOSE 8000
HEALTHCHECK --interval=30s --timeout=5s CMD python -c "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/health')"
CMD ["uvicorn", "app.api.main:create_app", "--factory", "--host", "0.0.0.0", "--port", "8000"]
