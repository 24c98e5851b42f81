# ertvr on one Docker host: compositor(s), renderers and a one-shot launcher. deploy/README.md is the
# operator's guide (two hosts, CURVE keys, data, swarm and Kubernetes).
#
#   docker compose -f deploy/docker-compose.yml build       # or see deploy/Dockerfile's header
#   mkdir -p deploy/out                                     # owned by you: the launcher writes there
#   docker compose -f deploy/docker-compose.yml up --scale renderer=3
#   SCENE=hydrogen-shaded.json docker compose -f deploy/docker-compose.yml up --scale renderer=3
#
# The launcher finds every renderer and compositor by its service name (deploy/compose-cluster.json,
# baked into the launcher image: dns://renderer:7100, dns://compositor:7200), ships every renderer its blocks
# (--ship-blocks: renderers need no data), writes out/frame.png and out/frame.stats.json beside this
# file, and tells the services to shut down (--shutdown-services; without it they would stay for the next
# launcher): then every container has exited and `up` returns.
#
# Variables (all optional; the defaults are after ":-"):
#   SCENE                a file of deploy/scenes (mounted at /scenes)         hydrogen.json
#   ERTVR_TIMEOUT        launcher: seconds to wait for any answer              120
#   ERTVR_LOG_LEVEL      services: error, warn, info or debug                  info
#   ERTVR_IDLE_TIMEOUT   services: exit after this many seconds without a message  300
#   ERTVR_REPLY_TIMEOUT  services: seconds to wait for a peer's answer during a frame  60
#   ERTVR_LAUNCHER_TIMEOUT services: once set up, exit when the launcher's heartbeat stops this long  10
#   ERTVR_IMAGE          the launcher's image (build it, or a registry's)      ertvr
#   ERTVR_SERVICE_IMAGE  the renderers' and compositors' image                 ertvr-service
#   ERTVR_UID, ERTVR_GID the launcher's user, who must be able to write deploy/out  1000
#
# CURVE (encryption and client authentication): the lines starting "#curve " below enable it. Generate
# the keys (deploy/README.md, "CURVE keys") into deploy/keys/, then
#   sed 's/^#curve //' deploy/docker-compose.yml > deploy/docker-compose.curve.yml
#   docker compose -f deploy/docker-compose.curve.yml up --scale renderer=3
# tests/deploy/validate_compose.py checks this file both as it is and with those lines enabled.
#
# This file keeps to a plain YAML subset (block mappings and sequences, one-line [flow] lists of
# scalars, quoted or plain scalars, no anchors) so that the validator can read it without PyYAML.

services:
  compositor:
    build:
      context: ..
      dockerfile: deploy/Dockerfile
      target: service
    image: ${ERTVR_SERVICE_IMAGE:-ertvr-service}
    command: ["ertvr-composite"]
    init: true
    environment:
      ERTVR_BIND: "tcp://0.0.0.0:7200"
      ERTVR_LOG_LEVEL: "${ERTVR_LOG_LEVEL:-info}"
      ERTVR_IDLE_TIMEOUT: "${ERTVR_IDLE_TIMEOUT:-300}"
      ERTVR_REPLY_TIMEOUT: "${ERTVR_REPLY_TIMEOUT:-60}"
      ERTVR_LAUNCHER_TIMEOUT: "${ERTVR_LAUNCHER_TIMEOUT:-10}"
#curve       ERTVR_CURVE_KEY: /run/secrets/ertvr_service_key
#curve       ERTVR_CURVE_ALLOWED: /run/secrets/ertvr_allowed_clients
#curve     secrets:
#curve       - ertvr_service_key
#curve       - ertvr_allowed_clients
    expose:
      - "7200"
    healthcheck:
      test: ["CMD", "bash", "-c", "exec 3<>/dev/tcp/127.0.0.1/7200"]
      interval: 2s
      timeout: 2s
      retries: 15
      start_period: 5s

  # Scalable: `up --scale renderer=N`; every replica answers to the name "renderer" on the project's
  # network, so no container_name and no published host port here.
  renderer:
    build:
      context: ..
      dockerfile: deploy/Dockerfile
      target: service
    image: ${ERTVR_SERVICE_IMAGE:-ertvr-service}
    command: ["ertvr-render"]
    init: true
    environment:
      ERTVR_BIND: "tcp://0.0.0.0:7100"
      ERTVR_LOG_LEVEL: "${ERTVR_LOG_LEVEL:-info}"
      ERTVR_IDLE_TIMEOUT: "${ERTVR_IDLE_TIMEOUT:-300}"
      ERTVR_REPLY_TIMEOUT: "${ERTVR_REPLY_TIMEOUT:-60}"
      ERTVR_LAUNCHER_TIMEOUT: "${ERTVR_LAUNCHER_TIMEOUT:-10}"
#curve       ERTVR_CURVE_KEY: /run/secrets/ertvr_service_key
#curve       ERTVR_CURVE_ALLOWED: /run/secrets/ertvr_allowed_clients
#curve     secrets:
#curve       - ertvr_service_key
#curve       - ertvr_allowed_clients
    expose:
      - "7100"
    healthcheck:
      test: ["CMD", "bash", "-c", "exec 3<>/dev/tcp/127.0.0.1/7100"]
      interval: 2s
      timeout: 2s
      retries: 15
      start_period: 5s

  # One shot: renders, writes ./out/frame.png, shuts the services down and exits.
  launcher:
    build:
      context: ..
      dockerfile: deploy/Dockerfile
      target: launcher
    image: ${ERTVR_IMAGE:-ertvr}
    command:
      - ertvr
      - render
      - /scenes/${SCENE:-hydrogen.json}
      - --cluster
      - /opt/ertvr/compose-cluster.json
      - --ship-blocks
      # The services are this compose project's: ended with the run, so `up` returns.
      - --shutdown-services
      - --out
      - /out/frame.png
      - --timeout
      - "${ERTVR_TIMEOUT:-120}"
#curve       - --curve-key
#curve       - /run/secrets/ertvr_launcher_key
#curve       - --curve-server
#curve       - /run/secrets/ertvr_service_pub
    init: true
    user: "${ERTVR_UID:-1000}:${ERTVR_GID:-1000}"
    volumes:
      - ./scenes:/scenes:ro
      - ./out:/out
#curve     secrets:
#curve       - ertvr_launcher_key
#curve       - ertvr_service_pub
    depends_on:
      compositor:
        condition: service_healthy
      renderer:
        condition: service_healthy

# The key files, from `ertvr keygen` (deploy/README.md): readable by uid 1000, the image's user.
#curve secrets:
#curve   ertvr_service_key:
#curve     file: ./keys/service.key
#curve   ertvr_allowed_clients:
#curve     file: ./keys/allowed-clients.txt
#curve   ertvr_launcher_key:
#curve     file: ./keys/launcher.key
#curve   ertvr_service_pub:
#curve     file: ./keys/service.pub
