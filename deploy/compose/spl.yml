# An SPL team of 7 robots: an override of docker-compose.yml (next to this file) that adds robot3 ... robot7
# and mounts team-spl.toml as every container's team config. Give both files, in this order:
#   docker compose -f deploy/compose/docker-compose.yml -f deploy/compose/spl.yml up --build
# The router, fieldsim, the two coordinator candidates and robot1, robot2 are docker-compose.yml's services.

x-spl-team: &spl-team
  volumes:
    - ./team-spl.toml:/app/deploy/compose/team.toml:ro   # the same target: it replaces team.toml's mount

x-robot: &robot
  image: casecoord:trial
  network_mode: host
  init: true
  restart: on-failure
  stop_signal: SIGTERM
  stop_grace_period: 10s
  depends_on:
    router:
      condition: service_healthy
  volumes:
    - ./team-spl.toml:/app/deploy/compose/team.toml:ro

services:
  router: *spl-team
  fieldsim: *spl-team
  retriever1: *spl-team
  retriever2: *spl-team
  robot1: *spl-team
  robot2: *spl-team

  robot3:
    <<: *robot
    command: ["robotd", "--config", "/app/deploy/compose/team.toml", "--robot", "3", "--log-format", "json"]

  robot4:
    <<: *robot
    command: ["robotd", "--config", "/app/deploy/compose/team.toml", "--robot", "4", "--log-format", "json"]

  robot5:
    <<: *robot
    command: ["robotd", "--config", "/app/deploy/compose/team.toml", "--robot", "5", "--log-format", "json"]

  robot6:
    <<: *robot
    command: ["robotd", "--config", "/app/deploy/compose/team.toml", "--robot", "6", "--log-format", "json"]

  robot7:
    <<: *robot
    command: ["robotd", "--config", "/app/deploy/compose/team.toml", "--robot", "7", "--log-format", "json"]
