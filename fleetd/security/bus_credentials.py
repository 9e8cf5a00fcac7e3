"""The fleet's bus credentials: a certificate authority and, per member, a key and a
certificate whose common name is the member's identity on the bus (docs/security.md).

``fleetd bus-credentials --dir D --robots r1 r2 ...`` writes them for a deployment; the
simulated runs write their own into the run directory.  Keys are written mode 0600.  The CA's
key stays in the directory to issue a new member later (``--add``): keep it on the station,
never copy it to a robot board, which needs only ``ca.pem``, ``<id>.pem`` and ``<id>.key``.

EC P-256 keys, certificates valid for ``valid_days`` (default 825).
"""
from __future__ import annotations

import datetime
import os
from dataclasses import dataclass
from pathlib import Path

from cryptography import x509
from cryptography.hazmat.primitives import hashes, serialization
from cryptography.hazmat.primitives.asymmetric import ec
from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID

from agents.config.bus import BusAccess, BusConfig, BusTls

CA_CERT, CA_KEY = "ca.pem", "ca.key"


@dataclass(frozen=True)
class Member:
    """One identity's files."""

    name: str
    certificate: Path
    private_key: Path


def _name(cn: str) -> x509.Name:
    return x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, cn)])


def _write(path: Path, data: bytes, private: bool) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600 if private else 0o644)
    with os.fdopen(fd, "wb") as f:
        f.write(data)
    os.replace(tmp, path)


def _key_pem(key: ec.EllipticCurvePrivateKey) -> bytes:
    return key.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8, serialization.NoEncryption())


class BusCredentials:
    """The CA and members' files in ``directory``."""

    def __init__(self, directory: str | Path):
        self.dir = Path(directory)

    @property
    def ca_certificate(self) -> Path:
        return self.dir / CA_CERT

    def has_ca(self) -> bool:
        return self.ca_certificate.is_file() and (self.dir / CA_KEY).is_file()

    def member(self, name: str) -> Member:
        return Member(name, self.dir / f"{name}.pem", self.dir / f"{name}.key")

    def create(self, names: list[str], valid_days: int = 825) -> list[Member]:
        """A new CA and a certificate for each of ``names`` (replacing what the directory held)."""
        self.create_ca(valid_days)
        return [self.add(n, valid_days) for n in names]

    def create_ca(self, valid_days: int = 825) -> None:
        """A new CA (replacing the directory's), no members yet."""
        self.dir.mkdir(parents=True, exist_ok=True)
        os.chmod(self.dir, 0o700)
        key = ec.generate_private_key(ec.SECP256R1())
        now = datetime.datetime.now(datetime.timezone.utc)
        ca = (x509.CertificateBuilder().subject_name(_name("fleetd-bus-ca")).issuer_name(_name("fleetd-bus-ca"))
              .public_key(key.public_key()).serial_number(x509.random_serial_number())
              .not_valid_before(now - datetime.timedelta(minutes=5)).not_valid_after(now + datetime.timedelta(days=valid_days))
              .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
              .add_extension(x509.KeyUsage(digital_signature=True, key_cert_sign=True, crl_sign=True, content_commitment=False,
                                           key_encipherment=False, data_encipherment=False, key_agreement=False,
                                           encipher_only=False, decipher_only=False), critical=True)
              .sign(key, hashes.SHA256()))
        _write(self.dir / CA_KEY, _key_pem(key), private=True)
        _write(self.ca_certificate, ca.public_bytes(serialization.Encoding.PEM), private=False)

    def add(self, name: str, valid_days: int = 825, common_name: str | None = None) -> Member:
        """Issue (or re-issue) ``name``'s key and certificate with the directory's CA; the
        certificate's common name is ``common_name`` (default: ``name``)."""
        try:
            ca = x509.load_pem_x509_certificate(self.ca_certificate.read_bytes())
            ca_key = serialization.load_pem_private_key((self.dir / CA_KEY).read_bytes(), password=None)
        except FileNotFoundError as exc:
            raise ValueError(f"{self.dir}: no CA here ({exc.filename}); create the credentials first") from None
        key = ec.generate_private_key(ec.SECP256R1())
        now = datetime.datetime.now(datetime.timezone.utc)
        cert = (x509.CertificateBuilder().subject_name(_name(common_name or name)).issuer_name(ca.subject).public_key(key.public_key())
                .serial_number(x509.random_serial_number())
                .not_valid_before(now - datetime.timedelta(minutes=5)).not_valid_after(now + datetime.timedelta(days=valid_days))
                .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
                .add_extension(x509.ExtendedKeyUsage([ExtendedKeyUsageOID.SERVER_AUTH, ExtendedKeyUsageOID.CLIENT_AUTH]),
                               critical=False)
                .sign(ca_key, hashes.SHA256()))
        m = self.member(name)
        _write(m.private_key, _key_pem(key), private=True)
        _write(m.certificate, cert.public_bytes(serialization.Encoding.PEM), private=False)
        return m

    def secure(self, bus: BusConfig, name: str, robots: tuple[str, ...]) -> BusConfig:
        """``bus`` as member ``name`` with mutual TLS and the fleet's access control: its endpoints
        turned to ``tls/``."""
        m = self.member(name)
        tls = BusTls(root_ca_certificate=str(self.ca_certificate), certificate=str(m.certificate),
                     private_key=str(m.private_key))
        return BusConfig.model_validate({**bus.model_dump(), "listen": tuple(_tls(e) for e in bus.listen),
                                         "connect": tuple(_tls(e) for e in bus.connect),
                                         "tls": tls.model_dump(), "access": BusAccess(robots=robots).model_dump()})


def _tls(endpoint: str) -> str:
    proto, sep, rest = endpoint.partition("/")
    return f"tls/{rest}" if sep and proto in ("tcp", "tls") else endpoint
