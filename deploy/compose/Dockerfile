# The casecoord image: the repository in /app, installed with pip at the exact versions of requirements.lock
# (console scripts casecoord, robotd, retrieverd, fieldsim on the PATH). Build from the repository root:
#   docker build -f deploy/compose/Dockerfile -t casecoord .
# (docker-compose.yml next to this file does that, with context ../..). Dockerfile.dockerignore keeps the
# local virtualenvs, outputs and caches out of the build context.
FROM python:3.11-slim

ENV PYTHONUNBUFFERED=1 \
    PYTHONDONTWRITEBYTECODE=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1

WORKDIR /app
COPY . /app
RUN pip install -r requirements.lock \
    && pip install --no-deps . \
    && useradd --system --no-create-home --home-dir /app --shell /usr/sbin/nologin casecoord

USER casecoord
EXPOSE 7447/tcp

# A Zenoh router by default; docker-compose.yml gives each service its own command.
CMD ["casecoord", "router", "--listen", "tcp/0.0.0.0:7447"]
