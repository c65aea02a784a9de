"""``casecoord security init DIR``: a certificate authority, a certificate per daemon and the Zenoh mutual-TLS
and access-control settings under which each daemon may publish only under its own keys.

Written under DIR (keys mode 0600):

* ``ca.pem`` (and ``ca.key``: keep it off the robots), and per daemon ``<name>.pem`` / ``<name>.key``, the
  certificate's common name being the daemon's name: ``robot-<id>`` per robot, ``retriever``, ``fieldsim``,
  ``router`` and ``lab`` (the launcher and the experiments);
* ``acl.json5``: the router's ``access_control`` block. Default deny; each daemon may put (and declare tokens)
  only under its own keys, may subscribe to the team's keys, and gets what it subscribed to.

A team config uses them with ``[bus] tls = "DIR"`` and ``connect = ["tls/HOST:7447"]``: each daemon picks its
own certificate by its name. The router holds the rules (``casecoord router --tls DIR``), so the daemons are
its clients.
"""

from __future__ import annotations

import datetime as dt
import ipaddress
import json
from pathlib import Path
from typing import Any

from cryptography import x509
from cryptography.hazmat.primitives import hashes, serialization
from cryptography.hazmat.primitives.asymmetric import ec
from cryptography.x509.oid import NameOID

DAYS = 400  # a season and a bit


def _name(cn: str) -> x509.Name:
    return x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, cn),
                      x509.NameAttribute(NameOID.ORGANIZATION_NAME, "casecoord")])


def _write_key(path: Path, key: ec.EllipticCurvePrivateKey) -> None:
    path.touch(mode=0o600)
    path.write_bytes(key.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8,
                                       serialization.NoEncryption()))


def _cert(subject: str, issuer: x509.Name, issuer_key: Any, key: Any, ca: bool, hosts: list[str]) -> x509.Certificate:
    now = dt.datetime.now(dt.UTC)
    b = (x509.CertificateBuilder().subject_name(_name(subject)).issuer_name(issuer).public_key(key.public_key())
         .serial_number(x509.random_serial_number()).not_valid_before(now - dt.timedelta(minutes=5))
         .not_valid_after(now + dt.timedelta(days=DAYS))
         .add_extension(x509.BasicConstraints(ca=ca, path_length=0 if ca else None), critical=True))
    if ca:
        b = b.add_extension(x509.KeyUsage(digital_signature=True, key_cert_sign=True, crl_sign=True,
                                          content_commitment=False, key_encipherment=False, data_encipherment=False,
                                          key_agreement=False, encipher_only=False, decipher_only=False), critical=True)
    else:
        sans: list[x509.GeneralName] = [x509.DNSName(subject)]
        for h in hosts:
            try:
                sans.append(x509.IPAddress(ipaddress.ip_address(h)))
            except ValueError:
                sans.append(x509.DNSName(h))
        b = b.add_extension(x509.SubjectAlternativeName(sans), critical=False)
        b = b.add_extension(x509.ExtendedKeyUsage([x509.oid.ExtendedKeyUsageOID.SERVER_AUTH,
                                                   x509.oid.ExtendedKeyUsageOID.CLIENT_AUTH]), critical=False)
    return b.sign(issuer_key, hashes.SHA256())


def daemon_names(robots: list[str]) -> list[str]:
    return [*(f"robot-{r}" for r in robots), "retriever", "fieldsim", "router", "lab"]


def acl(team: str, robots: list[str], retriever: str) -> dict[str, Any]:
    """The router's access control: each daemon puts only under its own keys (see the module docstring)."""
    root = f"casecoord/{team}"
    own: dict[str, list[str]] = {
        **{f"robot-{r}": [f"{root}/command/{r}", f"{root}/team/{r}", f"{root}/coord/{r}/*", f"{root}/game/{r}",
                          f"{root}/alive/robot/{r}", f"{root}/info/robot/{r}", f"{root}/report/robot/{r}"]
           for r in robots},
        # every coordinator candidate (docs/failover.md) runs as the retriever, on its own robot
        "retriever": [f"{root}/coord/c/*", f"{root}/sync/retriever/*", f"{root}/alive/retriever/*",
                      f"{root}/info/retriever/*", f"{root}/report/retriever/*"],
        "fieldsim": [f"{root}/perception/*", f"{root}/clock", f"{root}/field", f"{root}/alive/fieldsim/*",
                     f"{root}/info/fieldsim/*", f"{root}/report/fieldsim/*"],
        "lab": [f"{root}/control"],
    }
    rules: list[dict[str, Any]] = [
        {"id": "read the team", "permission": "allow", "flows": ["ingress"],
         "messages": ["declare_subscriber", "declare_liveliness_subscriber", "liveliness_query"],
         "key_exprs": [f"{root}/**"]},
        {"id": "deliver", "permission": "allow", "flows": ["egress"],
         "messages": ["put", "delete", "liveliness_token", "declare_subscriber", "declare_liveliness_subscriber",
                      "reply"], "key_exprs": [f"{root}/**"]},
    ]
    subjects = [{"id": name, "cert_common_names": [name]} for name in own]
    policies = [{"id": "everyone reads", "rules": ["read the team", "deliver"], "subjects": list(own)}]
    for name, keys in own.items():
        rules.append({"id": f"{name} writes", "permission": "allow", "flows": ["ingress"],
                      "messages": ["put", "delete", "liveliness_token"], "key_exprs": keys})
        policies.append({"id": f"{name} writes its own", "rules": [f"{name} writes"], "subjects": [name]})
    return {"enabled": True, "default_permission": "deny", "rules": rules, "subjects": subjects,
            "policies": policies}


class Exists(Exception):
    """The directory already holds a team's certificates (a new CA would lock every robot out)."""


def written_by(directory: Path, robots: list[str]) -> list[Path]:
    """Every file :func:`init` writes, in the order it writes them."""
    return [directory / "ca.key", directory / "ca.pem",
            *(directory / f"{n}.{ext}" for n in daemon_names(robots) for ext in ("key", "pem")),
            directory / "acl.json5"]


def init(directory: Path, team: str = "blue", robots: list[str] | None = None, retriever: str | None = None,
         hosts: list[str] | None = None, force: bool = False) -> dict[str, Path]:
    """Write the CA, a certificate and key per daemon and the router's ACL under ``directory``; the certificates
    and the ACL by name (``ca``, ``robot-1``, ..., ``acl``). :class:`Exists` when a CA is there, unless
    ``force``."""
    robots = robots or ["1", "2"]
    retriever = retriever or robots[0]
    hosts = ["localhost", "127.0.0.1", *(hosts or [])]
    if (directory / "ca.pem").exists() and not force:
        raise Exists(f"{directory} already holds a CA (ca.pem): new certificates would lock out every daemon that "
                     "has the old ones; give --force to replace them all")
    directory.mkdir(parents=True, exist_ok=True)
    out: dict[str, Path] = {}
    ca_key = ec.generate_private_key(ec.SECP256R1())
    ca = _cert(f"casecoord {team} CA", _name(f"casecoord {team} CA"), ca_key, ca_key, True, [])
    _write_key(directory / "ca.key", ca_key)
    (directory / "ca.pem").write_bytes(ca.public_bytes(serialization.Encoding.PEM))
    out["ca"] = directory / "ca.pem"
    for name in daemon_names(robots):
        key = ec.generate_private_key(ec.SECP256R1())
        cert = _cert(name, ca.subject, ca_key, key, False, hosts)
        _write_key(directory / f"{name}.key", key)
        (directory / f"{name}.pem").write_bytes(cert.public_bytes(serialization.Encoding.PEM))
        out[name] = directory / f"{name}.pem"
    (directory / "acl.json5").write_text(json.dumps(acl(team, robots, retriever), indent=2) + "\n")
    out["acl"] = directory / "acl.json5"
    return out
