"""The mission's small PKI for the Zenoh networks: one CA and a certificate per process.

Each side's Zenoh router (inside ``flight`` and ``ground station``) listens on TLS only and
requires the client's certificate (mutual TLS); the link bridge connects to both with its own.
The access control of :mod:`shared.access` names the bridge by its certificate's common name,
so a certificate of this CA under another name reaches a network but may do nothing on it.

A folder (default ``ops/keys/tls/``, git-ignored) holds ``ca.pem`` and ``ca.key`` (the CA: its
key never leaves the host that made it) and ``<process>.pem`` / ``<process>.key`` for each of
:data:`PROCESSES`. Private keys are 0600 and refused when others may read them. The whole folder
is made at once (:func:`make_pki`): it appears complete or not at all, so trials of a sweep that
race to make it on first use all end up with the winner's.
"""

from __future__ import annotations

import datetime as dt
import ipaddress
import os
import shutil
import stat
import tempfile
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

from cryptography import x509
from cryptography.exceptions import InvalidSignature
from cryptography.hazmat.primitives import hashes, serialization
from cryptography.hazmat.primitives.asymmetric import ec
from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID

from shared.auth import DEFAULT_KEYS_DIR
from shared.errors import FileFieldError

__all__ = ["DEFAULT_TLS_DIR", "PROCESSES", "COMMON_NAMES", "BRIDGE", "LOCAL_HOSTS", "Identity", "TlsError",
           "make_pki", "ensure_pki", "issue", "load_identity"]

DEFAULT_TLS_DIR = DEFAULT_KEYS_DIR / "tls"
BRIDGE = "link-bridge"
PROCESSES = ("ground", "flight", BRIDGE)  # one certificate each: the two routers and the bridge
COMMON_NAMES = {name: f"r2-{name}" for name in PROCESSES}
LOCAL_HOSTS = ("localhost", "127.0.0.1", "::1")  # every router certificate also names these
CA_NAME = "r2 mission CA"
CA_DAYS = 3650
CERT_DAYS = 825
_BACKDATE = dt.timedelta(minutes=5)  # a host whose clock is a little behind still accepts a new certificate


class TlsError(FileFieldError):
    """A certificate or key file that cannot be used: it names the file and why."""


@dataclass(frozen=True)
class Identity:
    """What one process presents and trusts on a TLS link."""

    ca: Path
    certificate: Path
    private_key: Path
    common_name: str


def make_pki(directory: str | Path = DEFAULT_TLS_DIR, hosts: Mapping[str, Iterable[str]] | None = None, *,
             replace: bool = False) -> Path:
    """A new CA and the certificates of :data:`PROCESSES` in ``directory``.

    ``hosts``: extra names or addresses a router is reached at (``{"flight": ["10.0.0.2"]}``),
    written into its certificate beside :data:`LOCAL_HOSTS` (the bridge checks them when it
    connects). Refuses an existing folder (FileExistsError) unless ``replace``."""
    directory = Path(directory)
    directory.parent.mkdir(parents=True, exist_ok=True)
    if directory.exists() and not replace:
        raise FileExistsError(f"{directory} exists (use --force to make a new CA and certificates)")
    hosts = {name: list(h) for name, h in (hosts or {}).items()}
    unknown = sorted(set(hosts) - set(PROCESSES))
    if unknown:
        raise ValueError(f"no process named {unknown[0]!r}: the processes are {', '.join(PROCESSES)}")
    tmp = Path(tempfile.mkdtemp(prefix=f".{directory.name}.", dir=directory.parent))
    try:
        ca_key = ec.generate_private_key(ec.SECP256R1())
        ca = _ca_certificate(ca_key)
        _write(tmp / "ca.pem", ca.public_bytes(serialization.Encoding.PEM), secret=False)
        _write(tmp / "ca.key", _key_pem(ca_key), secret=True)
        for name in PROCESSES:
            _issue_into(tmp, name, COMMON_NAMES[name], [*LOCAL_HOSTS, *hosts.get(name, [])], ca, ca_key)
        if replace and directory.exists():
            shutil.rmtree(directory)
        os.rename(tmp, directory)  # fails if another process made it meanwhile
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return directory


def ensure_pki(directory: str | Path = DEFAULT_TLS_DIR) -> bool:
    """Make the PKI if the folder does not exist yet; True if this call made it."""
    directory = Path(directory)
    if directory.exists():
        return False
    try:
        make_pki(directory)
    except OSError:
        if directory.exists():  # another trial made it first: use that one
            return False
        raise
    return True


def issue(directory: str | Path, name: str, common_name: str, hosts: Iterable[str] = LOCAL_HOSTS) -> Identity:
    """One more certificate of the folder's CA, ``<name>.pem``/``<name>.key`` (e.g. a
    certificate for a tool that may connect but not touch the link)."""
    directory = Path(directory)
    ca = _read_certificate(directory / "ca.pem")
    ca_key = _read_private_key(directory / "ca.key")
    if (directory / f"{name}.pem").exists():
        raise FileExistsError(f"{directory / f'{name}.pem'} exists")
    _issue_into(directory, name, common_name, list(hosts), ca, ca_key)
    return load_identity(directory, name)


def load_identity(directory: str | Path, name: str, *, now: dt.datetime | None = None) -> Identity:
    """The CA certificate and ``name``'s certificate and key from ``directory``, checked so that
    a broken file is named here rather than in a TLS handshake that just fails."""
    directory = Path(directory)
    now = now or dt.datetime.now(dt.timezone.utc)
    ca_path, cert_path, key_path = directory / "ca.pem", directory / f"{name}.pem", directory / f"{name}.key"
    ca = _read_certificate(ca_path)
    cert = _read_certificate(cert_path)
    key = _read_private_key(key_path)
    for path, c in ((ca_path, ca), (cert_path, cert)):
        if not c.not_valid_before_utc <= now <= c.not_valid_after_utc:
            raise TlsError(str(path), "validity", f"valid from {c.not_valid_before_utc:%Y-%m-%d %H:%M} to "
                           f"{c.not_valid_after_utc:%Y-%m-%d %H:%M} UTC, not now: make new ones with "
                           "`ground keys tls --force`")
    try:
        cert.verify_directly_issued_by(ca)
    except (ValueError, TypeError, InvalidSignature) as exc:
        raise TlsError(str(cert_path), "issuer", f"not issued by the CA of {ca_path}") from exc
    if key.public_key().public_bytes(*_SPKI) != cert.public_key().public_bytes(*_SPKI):
        raise TlsError(str(key_path), "key", f"does not belong to the certificate {cert_path}")
    names = cert.subject.get_attributes_for_oid(NameOID.COMMON_NAME)
    if not names:
        raise TlsError(str(cert_path), "subject", "has no common name")
    return Identity(ca_path, cert_path, key_path, str(names[0].value))


# ------------------------------------------------------------------ internals
_SPKI = (serialization.Encoding.DER, serialization.PublicFormat.SubjectPublicKeyInfo)


def _name(common_name: str) -> x509.Name:
    return x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, common_name)])


def _ca_certificate(key: ec.EllipticCurvePrivateKey) -> x509.Certificate:
    now = dt.datetime.now(dt.timezone.utc)
    usage = dict(digital_signature=True, key_cert_sign=True, crl_sign=True, content_commitment=False,
                 key_encipherment=False, data_encipherment=False, key_agreement=False, encipher_only=False,
                 decipher_only=False)
    return (x509.CertificateBuilder().subject_name(_name(CA_NAME)).issuer_name(_name(CA_NAME))
            .public_key(key.public_key()).serial_number(x509.random_serial_number())
            .not_valid_before(now - _BACKDATE).not_valid_after(now + dt.timedelta(days=CA_DAYS))
            .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
            .add_extension(x509.KeyUsage(**usage), critical=True)
            .add_extension(x509.SubjectKeyIdentifier.from_public_key(key.public_key()), critical=False)
            .sign(key, hashes.SHA256()))


def _issue_into(directory: Path, name: str, common_name: str, hosts: list[str], ca: x509.Certificate,
                ca_key: ec.EllipticCurvePrivateKey) -> None:
    now = dt.datetime.now(dt.timezone.utc)
    key = ec.generate_private_key(ec.SECP256R1())
    cert = (x509.CertificateBuilder().subject_name(_name(common_name)).issuer_name(ca.subject)
            .public_key(key.public_key()).serial_number(x509.random_serial_number())
            .not_valid_before(now - _BACKDATE).not_valid_after(now + dt.timedelta(days=CERT_DAYS))
            .add_extension(x509.SubjectAlternativeName([_san(h) for h in dict.fromkeys(hosts)]), critical=False)
            .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
            .add_extension(x509.ExtendedKeyUsage([ExtendedKeyUsageOID.SERVER_AUTH, ExtendedKeyUsageOID.CLIENT_AUTH]),
                           critical=False)
            .add_extension(x509.AuthorityKeyIdentifier.from_issuer_public_key(ca_key.public_key()), critical=False)
            .sign(ca_key, hashes.SHA256()))
    _write(directory / f"{name}.key", _key_pem(key), secret=True)
    _write(directory / f"{name}.pem", cert.public_bytes(serialization.Encoding.PEM), secret=False)


def _san(host: str) -> x509.GeneralName:
    try:
        return x509.IPAddress(ipaddress.ip_address(host))
    except ValueError:
        if not host or any(c.isspace() or c in "/:" for c in host):
            raise ValueError(f"{host!r} is neither a host name nor an IP address") from None
        return x509.DNSName(host)


def _key_pem(key: ec.EllipticCurvePrivateKey) -> bytes:
    return key.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8,
                             serialization.NoEncryption())


def _write(path: Path, data: bytes, *, secret: bool) -> None:
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600 if secret else 0o644)
    with os.fdopen(fd, "wb") as f:
        f.write(data)


def _read_certificate(path: Path) -> x509.Certificate:
    try:
        return x509.load_pem_x509_certificate(path.read_bytes())
    except FileNotFoundError as exc:
        raise TlsError(str(path), "file", "missing: make the certificates with `ground keys tls`") from exc
    except OSError as exc:
        raise TlsError(str(path), "file", f"cannot read: {exc.strerror or exc}") from exc
    except ValueError as exc:
        raise TlsError(str(path), "file", "not a PEM certificate") from exc


def _read_private_key(path: Path) -> ec.EllipticCurvePrivateKey:
    try:
        mode = path.stat().st_mode
        data = path.read_bytes()
    except FileNotFoundError as exc:
        raise TlsError(str(path), "file", "missing: make the certificates with `ground keys tls`") from exc
    except OSError as exc:
        raise TlsError(str(path), "file", f"cannot read: {exc.strerror or exc}") from exc
    if mode & (stat.S_IRWXG | stat.S_IRWXO):
        raise TlsError(str(path), "mode", f"{stat.filemode(mode)}: others may read this private key "
                       f"(chmod 600 {path})")
    try:
        key = serialization.load_pem_private_key(data, password=None)
    except (ValueError, TypeError) as exc:
        raise TlsError(str(path), "file", "not an unencrypted PEM private key") from exc
    if not isinstance(key, ec.EllipticCurvePrivateKey):
        raise TlsError(str(path), "key", "not an elliptic-curve key")
    return key
