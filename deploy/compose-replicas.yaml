# Several capture-server replicas on one PostgreSQL database
# (docs/replicas.md): a `postgres` service with its own volume and three
# replicas of the server sharing it, each on its own host port (50061-50063;
# any of them answers for every run).
#   CAPTURE_PG_PASSWORD=... docker compose -f deploy/compose-replicas.yaml up --build
# The store URL carries no password: the server reads it from PGPASSWORD
# (libpq), so it is never on a command line or in a log. The default
# password below is for a laptop only.
name: capture-replicas
services:
  postgres:
    image: docker.io/library/postgres:15-bookworm
    environment:
      POSTGRES_USER: capture
      POSTGRES_DB: capture
      POSTGRES_PASSWORD: ${CAPTURE_PG_PASSWORD:-capture-dev-only}
    volumes:
      - capture-pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD", "pg_isready", "-U", "capture", "-d", "capture", "-h", "127.0.0.1"]
      interval: 5s
      timeout: 5s
      retries: 10
  server:
    build: {context: .., dockerfile: deploy/Dockerfile, target: runtime}
    image: capture:dev
    depends_on: {postgres: {condition: service_healthy}}
    deploy: {replicas: 3}
    environment:
      CAPTURE_STORE: postgres://capture@postgres:5432/capture?sslmode=disable  # no TLS on the compose network
      PGPASSWORD: ${CAPTURE_PG_PASSWORD:-capture-dev-only}
    command: ["--listen", "0.0.0.0:50051", "--health-listen", "0.0.0.0:50052", "--data-dir", "/var/lib/capture/data",
              "--dds-domain", "0", "--dds-config", "/etc/capture/cyclonedds.xml", "--lease-seconds", "10",
              "--log-format", "json"]
    ports: ["127.0.0.1:50061-50063:50051"]
    stop_grace_period: 20s   # longer than the server's --drain-timeout (10 s)
    healthcheck:
      # NOT_SERVING (unhealthy) while the database is unavailable.
      test: ["CMD", "capturectl", "--server", "127.0.0.1:50052", "health"]
      interval: 10s
      timeout: 5s
      retries: 3
      start_period: 5s
volumes:
  capture-pgdata: {}
