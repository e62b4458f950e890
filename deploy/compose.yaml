# A local stack: the prediction service, Prometheus with the shipped config and rules, Grafana with
# the dashboard. From the repository root:
#   podman-compose -f deploy/compose.yaml up -d      (or: docker compose -f deploy/compose.yaml up -d)
# gRPC on localhost:50051, Prometheus on http://localhost:9091, Grafana on http://localhost:3000
# (admin / admin). The mmst image is built from the Dockerfile (scripts/container.sh builds it
# without a Docker engine).
services:
  mmst-server:
    image: localhost/mmst:latest
    build:
      context: ..
      dockerfile: Dockerfile
    # The image's model repository on a named volume (filled from the image on first use): add a
    # version with `docker cp` into a staging folder and a rename (deploy/README.md, "Shipping a
    # model"); the server scans it every 10 s.
    command: ["--port", "50051", "--metrics-port", "9090", "--model-repository", "/usr/local/share/mmst/models",
              "--repository-poll-s", "10"]
    volumes:
      - models:/usr/local/share/mmst/models
    ports:
      - "50051:50051"
    healthcheck:
      test: ["CMD", "/usr/local/bin/mmst-client", "health", "--target", "127.0.0.1:50051", "--deadline-ms", "1000"]
      interval: 10s
      timeout: 3s
      start_period: 60s
      retries: 3
    stop_grace_period: 30s
  prometheus:
    image: docker.io/prom/prometheus:v2.42.0
    command: ["--config.file=/etc/prometheus/prometheus.yml", "--web.listen-address=:9090"]
    volumes:
      - ./prometheus:/etc/prometheus:ro
    ports:
      - "9091:9090"
    depends_on: [mmst-server]
  grafana:
    image: docker.io/grafana/grafana:10.2.0
    environment:
      GF_SECURITY_ADMIN_PASSWORD: admin
    volumes:
      - ./grafana/provisioning:/etc/grafana/provisioning:ro
      - ./grafana/dashboards:/var/lib/grafana/dashboards:ro
    ports:
      - "3000:3000"
    depends_on: [prometheus]
volumes:
  models:
