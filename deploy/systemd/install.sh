#!/bin/sh
# Install casecoord and its systemd units on this host, from a checkout of the repository (as root):
#
#   sudo deploy/systemd/install.sh --router 192.168.1.10                       # from the package index
#   sudo deploy/systemd/install.sh --router 192.168.1.10 --wheelhouse DIR      # offline, from a wheelhouse
#
# It creates the system user casecoord, copies the checkout to /opt/casecoord/src, makes the virtualenv
# /opt/casecoord/.venv with the exact versions of requirements.lock, installs /etc/casecoord (team.toml from
# deploy/systemd/team.toml with [bus] connect set to the router, field.toml, retrieval.toml, cases/), checks that
# the config validates, and installs the units (systemctl daemon-reload; nothing is enabled or started). An
# existing /etc/casecoord/team.toml is kept (give --force to replace it). Run it again after an update.
# A wheelhouse is what `make wheelhouse` writes (deploy/wheelhouse: the locked wheels and casecoord's own).
set -eu

usage() {
    echo "usage: $0 --router HOST [--port 7447] [--wheelhouse DIR] [--force]" >&2
    exit 2
}

router="" port=7447 wheelhouse="" force=0
while [ $# -gt 0 ]; do
    case "$1" in
        --router) [ $# -ge 2 ] || usage; router=$2; shift 2 ;;
        --port) [ $# -ge 2 ] || usage; port=$2; shift 2 ;;
        --wheelhouse) [ $# -ge 2 ] || usage; wheelhouse=$2; shift 2 ;;
        --force) force=1; shift ;;
        -h|--help) usage ;;
        *) echo "$0: unknown argument $1" >&2; usage ;;
    esac
done
[ -n "$router" ] || usage
case "$router" in *[!A-Za-z0-9.:-]*) echo "$0: --router $router: a host name or an IP address" >&2; exit 2 ;; esac
case "$port" in ''|*[!0-9]*) echo "$0: --port $port: a port number" >&2; exit 2 ;; esac
[ "$(id -u)" -eq 0 ] || { echo "$0: run it as root (sudo)" >&2; exit 1; }
src=$(cd "$(dirname "$0")/../.." && pwd)
if [ -n "$wheelhouse" ]; then
    wheelhouse=$(cd "$wheelhouse" && pwd) || { echo "$0: --wheelhouse: no such folder" >&2; exit 1; }
    pip="--no-index --find-links $wheelhouse"
else
    pip=""
fi

echo "user casecoord and /opt/casecoord"
id casecoord >/dev/null 2>&1 || useradd --system --home-dir /opt/casecoord --shell /usr/sbin/nologin casecoord
install -d -m 0755 /opt/casecoord /opt/casecoord/src
tar -C "$src" --exclude=./.git --exclude='./.venv*' --exclude=./out --exclude=./deploy/wheelhouse \
    --exclude='*/__pycache__' -cf - . | tar -C /opt/casecoord/src -xf -

echo "virtualenv /opt/casecoord/.venv (requirements.lock)"
[ -x /opt/casecoord/.venv/bin/python ] || python3 -m venv /opt/casecoord/.venv
# shellcheck disable=SC2086  # $pip is a list of options
/opt/casecoord/.venv/bin/pip install --quiet --disable-pip-version-check $pip -r /opt/casecoord/src/requirements.lock
if [ -n "$wheelhouse" ]; then
    # shellcheck disable=SC2086
    /opt/casecoord/.venv/bin/pip install --quiet --disable-pip-version-check $pip --no-deps --force-reinstall casecoord
else
    /opt/casecoord/.venv/bin/pip install --quiet --disable-pip-version-check --no-deps --force-reinstall \
        /opt/casecoord/src
fi

echo "config /etc/casecoord"
install -d -m 0755 /etc/casecoord
if [ ! -e /etc/casecoord/team.toml ] || [ "$force" -eq 1 ]; then
    sed "s#^connect = \[\"tcp/192.168.1.10:7447\"\]#connect = [\"tcp/$router:$port\"]#" \
        "$src/deploy/systemd/team.toml" > /etc/casecoord/team.toml
    chmod 0644 /etc/casecoord/team.toml
else
    echo "  kept /etc/casecoord/team.toml (--force replaces it)"
fi
install -m 0644 "$src/config/field.toml" "$src/config/retrieval.toml" /etc/casecoord/
rm -rf /etc/casecoord/cases
cp -rT "$src/cases" /etc/casecoord/cases
chmod -R a+rX /etc/casecoord
runuser -u casecoord -- /opt/casecoord/.venv/bin/python -c \
    "from casecoord.net.team import load_team; t = load_team('/etc/casecoord/team.toml'); \
print('  team', t.name, 'robots', ', '.join(t.file.team.robots), 'router', ', '.join(t.file.bus.connect))"

echo "units /etc/systemd/system"
install -m 0644 "$src"/deploy/systemd/*.service /etc/systemd/system/
systemctl daemon-reload
echo "done: enable what runs on this host, e.g. systemctl enable --now casecoord-router robotd@1 retrieverd@1 robotd@2 retrieverd@2"
