# A server and N workers on one Docker host:
#   export GRAINFRAC_SUBMITTER_TOKEN=... GRAINFRAC_WORKER_TOKEN=...
#   docker compose -f deploy/docker/compose.yaml up -d --scale worker=4
name: grainfrac
services:
  server:
    build:
      context: ../..
      dockerfile: deploy/docker/Dockerfile
    image: grainfrac:latest
    command: ["grainfrac-server", "--db", "/var/lib/grainfrac/grainfrac.sqlite", "--listen", "0.0.0.0:8080"]
    environment:
      # Listening beyond loopback needs both tokens.
      GRAINFRAC_SUBMITTER_TOKEN: ${GRAINFRAC_SUBMITTER_TOKEN:?set GRAINFRAC_SUBMITTER_TOKEN}
      GRAINFRAC_WORKER_TOKEN: ${GRAINFRAC_WORKER_TOKEN:?set GRAINFRAC_WORKER_TOKEN}
      GRAINFRAC_LEASE_S: "60"
    ports:
      - "8080:8080"
    volumes:
      - grainfrac-data:/var/lib/grainfrac
    stop_grace_period: 30s
    restart: unless-stopped
  worker:
    image: grainfrac:latest
    command: ["grainfrac-worker", "--server", "http://server:8080", "--log-format", "json"]
    environment:
      GRAINFRAC_WORKER_TOKEN: ${GRAINFRAC_WORKER_TOKEN:?set GRAINFRAC_WORKER_TOKEN}
      # One realization per core of the container (default: every core it sees).
      GRAINFRAC_CONCURRENCY: ${GRAINFRAC_CONCURRENCY:-2}
      GRAINFRAC_GRACE_S: "45"
    deploy:
      replicas: 2
    # More than --grace-s: running realizations finish or are handed back before SIGKILL.
    stop_grace_period: 60s
    depends_on:
      - server
    restart: unless-stopped
volumes:
  grainfrac-data: {}
