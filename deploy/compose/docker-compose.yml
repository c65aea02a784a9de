# A multi-robot trial in containers on one host: a Zenoh router, the simulated field, two coordinator
# candidates and two robots, each in its own container, all Zenoh clients of the router (team.toml next to this file). Every
# container uses the host's network, so the team talks over the host's loopback (and daemons on the host, or
# `casecoord up --no-router`, can join it at tcp/127.0.0.1:7447). See README.md next to this file.
#   docker compose -f deploy/compose/docker-compose.yml up --build                  # from the package index
#   make wheelhouse && CASECOORD_WHEELHOUSE=deploy/wheelhouse \
#       docker compose -f deploy/compose/docker-compose.yml up --build              # offline
# CASECOORD_BASE: the base image (default python:3.11-slim); CASECOORD_MINUTES: the game's length (10).

x-casecoord: &casecoord
  image: casecoord:trial
  build:
    context: ../..                          # the repository root
    dockerfile: deploy/compose/Dockerfile   # relative to the context
    args:
      BASE: ${CASECOORD_BASE:-python:3.11-slim}
      WHEELHOUSE: ${CASECOORD_WHEELHOUSE:-}
  network_mode: host
  init: true                                # reap children; SIGTERM reaches the daemon
  restart: on-failure
  stop_signal: SIGTERM
  stop_grace_period: 10s
  volumes:
    - ./team.toml:/app/deploy/compose/team.toml:ro

x-after-router: &after-router
  depends_on:
    router:
      condition: service_healthy            # its port accepts connections (the daemons would wait for it anyway)

services:
  router:
    <<: *casecoord
    command: ["casecoord", "router", "--listen", "tcp/127.0.0.1:7447"]
    healthcheck:
      test: ["CMD", "python", "-c", "import socket; socket.create_connection(('127.0.0.1', 7447), 1).close()"]
      interval: 2s
      timeout: 2s
      retries: 15
      start_period: 2s

  fieldsim:
    <<: [*casecoord, *after-router]
    command: ["fieldsim", "--config", "/app/deploy/compose/team.toml", "--lockstep",
              "--minutes", "${CASECOORD_MINUTES:-10}", "--log-format", "json"]

  retriever1:                                # coordinator candidates: one active per term (docs/failover.md)
    <<: [*casecoord, *after-router]
    command: ["retrieverd", "--config", "/app/deploy/compose/team.toml", "--robot", "1", "--log-format", "json"]

  retriever2:
    <<: [*casecoord, *after-router]
    command: ["retrieverd", "--config", "/app/deploy/compose/team.toml", "--robot", "2", "--log-format", "json"]

  robot1:
    <<: [*casecoord, *after-router]
    command: ["robotd", "--config", "/app/deploy/compose/team.toml", "--robot", "1", "--log-format", "json"]

  robot2:
    <<: [*casecoord, *after-router]
    command: ["robotd", "--config", "/app/deploy/compose/team.toml", "--robot", "2", "--log-format", "json"]
