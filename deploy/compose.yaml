# capture on a Docker host: the server with a volume for its data dir, and a
# watcher client. DDS crosses the containers with unicast discovery: each
# side lists the other by service name (deploy/cyclonedds-compose.xml),
# multicast off. Health is checked through grpc.health.v1 with capturectl.
#   docker compose -f deploy/compose.yaml up --build
name: capture
services:
  server:
    build: {context: .., dockerfile: deploy/Dockerfile, target: runtime}
    image: capture:dev
    command: ["--listen", "0.0.0.0:50051", "--health-listen", "0.0.0.0:50052", "--data-dir", "/var/lib/capture/data",
              "--dds-domain", "0", "--dds-config", "/etc/capture/cyclonedds-compose.xml", "--log-format", "json"]
    volumes:
      - capture-data:/var/lib/capture
      - ./cyclonedds-compose.xml:/etc/capture/cyclonedds-compose.xml:ro
    ports: ["127.0.0.1:50051:50051"]
    stop_grace_period: 20s   # longer than the server's --drain-timeout (10 s)
    healthcheck:
      test: ["CMD", "capturectl", "--server", "127.0.0.1:50052", "health"]
      interval: 10s
      timeout: 5s
      retries: 3
      start_period: 5s
  watcher:
    image: capture:dev
    depends_on: {server: {condition: service_healthy}}
    entrypoint: ["/bin/sh", "-c"]
    # Submits the paper's free-shape case at real time and prints it live over DDS.
    command: ["capturectl --server server:50051 --dds-config /etc/capture/cyclonedds-compose.xml submit /usr/share/capture/scenarios/paper_t1_45deg_free_shape_lse.json --realtime-factor 1 --watch"]
    volumes:
      - ./cyclonedds-compose.xml:/etc/capture/cyclonedds-compose.xml:ro
volumes:
  capture-data: {}
