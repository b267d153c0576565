# Delineate on several containers: the API (with the supervisor that dispatches jobs), Dask workers that
# run them (a job's LD tiles fan out as Dask tasks), a Dask scheduler, and PostgreSQL as the job store.
#   DELINEATE_API_KEYS=change-me docker compose -f docker/compose.yaml up --build --scale workers=3
# Input files go in ./data (mounted read-only at /data on the API and the workers); job files live in
# the shared `jobs` volume, which every container sees at the same path.
name: delineate

x-delineate: &delineate
  image: delineate:latest
  build:
    context: ..
    dockerfile: docker/Dockerfile
  environment:
    DELINEATE_DATABASE_URL: postgresql://delineate:delineate@postgres:5432/delineate
    DELINEATE_EXECUTOR: tcp://scheduler:8786
    DELINEATE_DATA_DIR: /srv/delineate
    DELINEATE_DATA_ROOTS: /data
    DELINEATE_API_KEYS: ${DELINEATE_API_KEYS:?set DELINEATE_API_KEYS (comma-separated API keys)}
    # the base of Location and links when clients reach the API by another name than localhost:
    # DELINEATE_PUBLIC_URL: https://roads.example.org
  volumes:
    - jobs:/srv/delineate
    - ./data:/data:ro
  restart: unless-stopped

services:
  postgres:
    image: postgres:15
    environment:
      POSTGRES_USER: delineate
      POSTGRES_PASSWORD: delineate
      POSTGRES_DB: delineate
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U delineate -d delineate"]
      interval: 5s
      timeout: 3s
      retries: 20
    restart: unless-stopped

  scheduler:
    <<: *delineate
    command: ["dask", "scheduler", "--host", "0.0.0.0", "--port", "8786", "--no-dashboard"]
    healthcheck:
      test: ["CMD", "python", "-c", "import socket; socket.create_connection(('127.0.0.1', 8786), 2)"]
      interval: 5s
      timeout: 3s
      retries: 20

  workers:
    <<: *delineate
    command: ["dask", "worker", "tcp://scheduler:8786", "--nworkers", "1", "--nthreads", "2",
              "--no-dashboard"]
    depends_on:
      scheduler:
        condition: service_healthy
      postgres:
        condition: service_healthy

  api:
    <<: *delineate
    command: ["delineate", "serve", "--host", "0.0.0.0", "--port", "8000"]
    ports:
      - "8000:8000"
    depends_on:
      scheduler:
        condition: service_healthy
      postgres:
        condition: service_healthy

volumes:
  jobs:
  pgdata:
