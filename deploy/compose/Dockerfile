# The casecoord image: the repository in /app, the exact versions of requirements.lock in the virtualenv
# /opt/casecoord (console scripts casecoord, robotd, retrieverd, fieldsim on the PATH), run as the user casecoord.
# Build from the repository root (docker-compose.yml next to this file does that, with context ../..):
#   docker build -f deploy/compose/Dockerfile -t casecoord .                       # from the package index
#   make wheelhouse && docker build -f deploy/compose/Dockerfile --build-arg WHEELHOUSE=deploy/wheelhouse \
#       -t casecoord .                                                            # offline, from a wheelhouse
# BASE is any image with Python 3.11 and its venv module: the public python:3.11-slim by default, or a Debian
# made with debootstrap where no registry is reachable (docs/deployment.md). .dockerignore at the root keeps the
# local virtualenvs, outputs and caches out of the build context.
ARG BASE=python:3.11-slim

# the virtualenv, built from the index or the wheelhouse; the wheelhouse stays in this stage
FROM ${BASE} AS build
# empty: pip installs from the package index; a folder of the context: from its wheels only (no network)
ARG WHEELHOUSE=
ENV PIP_NO_CACHE_DIR=1 PIP_DISABLE_PIP_VERSION_CHECK=1 PYTHONDONTWRITEBYTECODE=1 PATH=/opt/casecoord/bin:$PATH
WORKDIR /app
COPY . /app
RUN python3 -m venv /opt/casecoord \
    && if [ -n "$WHEELHOUSE" ]; then \
           pip install --no-index --find-links "/app/$WHEELHOUSE" -r requirements.lock \
           && pip install --no-index --find-links "/app/$WHEELHOUSE" --no-deps casecoord; \
       else \
           pip install -r requirements.lock && pip install --no-deps . ; \
       fi \
    && rm -rf /app/deploy/wheelhouse

FROM ${BASE}
ENV PYTHONUNBUFFERED=1 PYTHONDONTWRITEBYTECODE=1 PATH=/opt/casecoord/bin:$PATH
COPY --from=build /opt/casecoord /opt/casecoord
COPY --from=build /app /app
WORKDIR /app
RUN id casecoord >/dev/null 2>&1 || useradd --system --no-create-home --home-dir /app \
        --shell /usr/sbin/nologin casecoord
USER casecoord
EXPOSE 7447/tcp

# A Zenoh router by default; docker-compose.yml gives each service its own command.
CMD ["casecoord", "router", "--listen", "tcp/0.0.0.0:7447"]
