# Production-like stack: PostgreSQL, Redis, the API and Celery workers sharing one image,
# behind a TLS-terminating reverse proxy (Caddy) so that the lab's browsers reach it over
# HTTPS (the session cookie is Secure). The settings are the environment variables read by
# backend/settings.py; the proxy's are SLIMTUBE_HOST and the certificate files (see
# deploy/Caddyfile and docs/deployment.md):
#   SLIMTUBE_HOST=slimtube.lab.example TLS_CERT_DIR=/etc/slimtube/tls docker compose up -d
# (Docker cannot run on the development machine; the embedded default is scripts/run.sh.)
x-app: &app
  build: .
  image: slimtube:latest
  environment:
    DATABASE_URL: postgresql+psycopg://slimtube:slimtube@postgres:5432/slimtube
    BROKER_URL: redis://redis:6379/0
    DATA_DIR: /data
    MAX_UPLOAD_BYTES: "52428800"
    JOB_MAX_DELIVERIES: "3"
    JOB_VISIBILITY_TIMEOUT_S: "43200"
    CELERY_QUEUE: slimtube
    # Snapshots and checkpoints of pore-scale runs: one volume shared by the API (which
    # serves snapshots) and every worker (a resumed run finds its checkpoint there).
    RESULTS_DIR: /results
    JOB_HEARTBEAT_S: "5"
    JOB_STALE_AFTER_S: "60"
    SPH_CHECKPOINT_EVERY_S: "180"
  volumes:
    - data:/data
    - results:/results
  depends_on:
    postgres:
      condition: service_healthy
    redis:
      condition: service_healthy

services:
  postgres:
    image: postgres:16
    environment:
      POSTGRES_USER: slimtube
      POSTGRES_PASSWORD: slimtube
      POSTGRES_DB: slimtube
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U slimtube -d slimtube"]
      interval: 5s
      timeout: 3s
      retries: 20

  redis:
    image: redis:7
    command: ["redis-server", "--appendonly", "yes"]
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 5s
      timeout: 3s
      retries: 20

  migrate:
    <<: *app
    command: ["python", "-m", "backend", "migrate"]
    restart: "no"

  api:
    <<: *app
    # Reached only through the proxy (no published port); the client address of each
    # request is the one the proxy forwards (sign-in rate limit per address).
    command: ["python", "-m", "uvicorn", "backend.main:create_app", "--factory",
              "--host", "0.0.0.0", "--port", "8000", "--workers", "2",
              "--proxy-headers", "--forwarded-allow-ips", "*"]
    expose:
      - "8000"
    depends_on:
      migrate:
        condition: service_completed_successfully
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/api/v1/health', timeout=3)"]
      interval: 10s
      timeout: 5s
      retries: 10

  proxy:
    image: caddy:2
    environment:
      SLIMTUBE_HOST: ${SLIMTUBE_HOST:?set SLIMTUBE_HOST to the host name the lab uses}
      TLS_CERT_FILE: /certs/${TLS_CERT_NAME:-server.crt}
      TLS_KEY_FILE: /certs/${TLS_KEY_NAME:-server.key}
      API_UPSTREAM: api:8000
    volumes:
      - ./deploy/Caddyfile:/etc/caddy/Caddyfile:ro
      - ${TLS_CERT_DIR:?set TLS_CERT_DIR to the folder holding the certificate and key}:/certs:ro
    ports:
      - "443:443"
      - "80:80"
    depends_on:
      api:
        condition: service_healthy
    restart: unless-stopped

  worker:
    <<: *app
    command: ["python", "-m", "celery", "-A", "worker.celery_app", "worker",
              "--loglevel=INFO", "--concurrency=2", "--without-gossip", "--without-mingle"]
    depends_on:
      migrate:
        condition: service_completed_successfully
    healthcheck:
      test: ["CMD-SHELL", "python -m celery -A worker.celery_app inspect ping -d celery@$$HOSTNAME --timeout 5"]
      interval: 30s
      timeout: 10s
      retries: 5

volumes:
  pgdata:
  data:
  results:
