"""The mission's PKI: one CA, a certificate per process, secrets 0600, broken files named."""

from __future__ import annotations

import datetime as dt
import shutil
import threading

import pytest
from cryptography import x509
from cryptography.x509.oid import NameOID

from shared.tls import COMMON_NAMES, PROCESSES, TlsError, ensure_pki, issue, load_identity, make_pki


@pytest.fixture(scope="module")
def pki(tmp_path_factory):
    return make_pki(tmp_path_factory.mktemp("keys") / "tls", {"flight": ["10.1.2.3", "flight.example.org"]})


def _cert(path) -> x509.Certificate:
    return x509.load_pem_x509_certificate(path.read_bytes())


def test_a_ca_and_one_certificate_per_process_signed_by_it(pki):
    assert sorted(p.name for p in pki.iterdir()) == sorted(
        ["ca.pem", "ca.key", *(f"{n}.{e}" for n in PROCESSES for e in ("pem", "key"))])
    assert pki.stat().st_mode & 0o777 == 0o700
    assert all(p.stat().st_mode & 0o777 == 0o600 for p in pki.glob("*.key"))
    ca = _cert(pki / "ca.pem")
    assert ca.extensions.get_extension_for_class(x509.BasicConstraints).value.ca
    for name in PROCESSES:
        identity = load_identity(pki, name)
        assert identity.common_name == COMMON_NAMES[name] == f"r2-{name}"
        cert = _cert(identity.certificate)
        cert.verify_directly_issued_by(ca)
        assert not cert.extensions.get_extension_for_class(x509.BasicConstraints).value.ca
    assert COMMON_NAMES["link-bridge"] == "r2-link-bridge"


def test_router_certificates_name_the_hosts_they_are_reached_at(pki):
    def names(process):
        san = _cert(pki / f"{process}.pem").extensions.get_extension_for_class(x509.SubjectAlternativeName).value
        return set(san.get_values_for_type(x509.DNSName)), set(map(str, san.get_values_for_type(x509.IPAddress)))

    assert names("flight") == ({"localhost", "flight.example.org"}, {"127.0.0.1", "::1", "10.1.2.3"})
    assert names("ground") == ({"localhost"}, {"127.0.0.1", "::1"})


def test_an_existing_folder_is_kept_unless_replaced(tmp_path):
    tls = tmp_path / "tls"
    assert ensure_pki(tls) is True
    ca = (tls / "ca.pem").read_bytes()
    assert ensure_pki(tls) is False and (tls / "ca.pem").read_bytes() == ca
    with pytest.raises(FileExistsError, match="--force"):
        make_pki(tls)
    make_pki(tls, replace=True)
    assert (tls / "ca.pem").read_bytes() != ca
    assert [p.name for p in tmp_path.iterdir()] == ["tls"]  # no temporary folder left behind


def test_trials_racing_to_make_it_all_use_one(tmp_path):
    tls, made, barrier = tmp_path / "tls", [], threading.Barrier(4)

    def first_use():
        barrier.wait()
        made.append(ensure_pki(tls))

    threads = [threading.Thread(target=first_use) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert sorted(made) == [False, False, False, True]
    for name in PROCESSES:
        load_identity(tls, name)  # complete and consistent: every certificate from the one CA
    assert [p.name for p in tmp_path.iterdir()] == ["tls"]


def test_bad_hosts_and_processes_are_refused(tmp_path):
    with pytest.raises(ValueError, match="'ground station'"):
        make_pki(tmp_path / "a", {"ground": ["ground station"]})
    with pytest.raises(ValueError, match="no process named 'rover'"):
        make_pki(tmp_path / "b", {"rover": ["x"]})
    assert list(tmp_path.iterdir()) == []


def test_another_certificate_of_the_ca_under_another_name(pki, tmp_path):
    tls = shutil.copytree(pki, tmp_path / "tls")
    identity = issue(tls, "tool", "r2-tool")
    assert identity.common_name == "r2-tool"
    assert _cert(identity.certificate).subject.get_attributes_for_oid(NameOID.COMMON_NAME)[0].value == "r2-tool"
    assert (tls / "tool.key").stat().st_mode & 0o777 == 0o600


def test_broken_files_are_named_with_what_is_wrong(pki, tmp_path):
    tls = shutil.copytree(pki, tmp_path / "tls")
    other = make_pki(tmp_path / "other")

    (tls / "ground.key").unlink()
    with pytest.raises(TlsError, match=r"ground\.key: file: missing: make the certificates with `ground keys tls`"):
        load_identity(tls, "ground")

    (tls / "flight.key").chmod(0o644)
    with pytest.raises(TlsError, match=r"flight\.key: mode: -rw-r--r--: others may read this private key"):
        load_identity(tls, "flight")
    (tls / "flight.key").chmod(0o600)

    shutil.copy(other / "flight.pem", tls / "flight.pem")  # a certificate of another CA
    with pytest.raises(TlsError, match=r"flight\.pem: issuer: not issued by the CA of .*ca\.pem"):
        load_identity(tls, "flight")

    shutil.copy(tls / "link-bridge.key", tls / "tool.key")
    shutil.copy(pki / "flight.pem", tls / "tool.pem")  # a key that is not the certificate's
    with pytest.raises(TlsError, match=r"tool\.key: key: does not belong to the certificate"):
        load_identity(tls, "tool")

    (tls / "ca.pem").write_text("not a certificate\n")
    with pytest.raises(TlsError, match=r"ca\.pem: file: not a PEM certificate"):
        load_identity(tls, "link-bridge")


def test_an_expired_certificate_is_refused_saying_how_to_renew(pki):
    later = dt.datetime.now(dt.timezone.utc) + dt.timedelta(days=900)
    with pytest.raises(TlsError, match=r"link-bridge\.pem: validity: .* not now: .*ground keys tls --force"):
        load_identity(pki, "link-bridge", now=later)
