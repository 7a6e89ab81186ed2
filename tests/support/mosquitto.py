"""A real mosquitto broker for the tests, and a subscriber that remembers what it heard.

``Broker(tmp_path, users=..., acl=..., tls=...)`` writes a mosquitto config, a hashed
password file (mosquitto_passwd), an ACL file and, for TLS, uses a test CA made by
``make_test_ca`` (cryptography; keys only in the tmp dir). ``start()`` runs mosquitto on
an ephemeral 127.0.0.1 port and returns once it accepts connections; ``kill()`` is
SIGKILL; ``start()`` again reuses the port. Persistence is on with a save after every
change, so persistent sessions survive a kill (``wait_saved(client_id)``).
"""

import datetime
import ipaddress
import json
import os
import shutil
import signal
import socket
import subprocess
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import paho.mqtt.client as paho

MOSQUITTO = shutil.which("mosquitto") or "/usr/sbin/mosquitto"
MOSQUITTO_PASSWD = shutil.which("mosquitto_passwd") or "/usr/bin/mosquitto_passwd"
START_TIMEOUT_S = 10.0
POLL_S = 0.02


def wait_for(condition: Callable[[], Any], timeout_s: float, what: str) -> Any:
    """Poll ``condition`` until it is truthy (its value) or fail after ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    while True:
        value = condition()
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")
        time.sleep(POLL_S)


def free_port() -> int:
    """A TCP port on 127.0.0.1 nobody listens on now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@dataclass(frozen=True)
class TlsFiles:
    """PEM files of a test CA, the broker's certificate and a client certificate."""

    ca: Path
    server_cert: Path
    server_key: Path
    client_cert: Path
    client_key: Path


def make_test_ca(directory: Path) -> TlsFiles:
    """A CA, a server certificate for 127.0.0.1/localhost and a client one, all signed by it."""
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes, serialization
    from cryptography.hazmat.primitives.asymmetric import ec
    from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID

    directory.mkdir(parents=True, exist_ok=True)
    now = datetime.datetime.now(datetime.UTC)

    def name(cn: str) -> x509.Name:
        return x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, cn)])

    def write_key(key: ec.EllipticCurvePrivateKey, path: Path) -> Path:
        path.write_bytes(
            key.private_bytes(
                serialization.Encoding.PEM,
                serialization.PrivateFormat.PKCS8,
                serialization.NoEncryption(),
            )
        )
        path.chmod(0o600)
        return path

    def write_cert(cert: x509.Certificate, path: Path) -> Path:
        path.write_bytes(cert.public_bytes(serialization.Encoding.PEM))
        return path

    ca_key = ec.generate_private_key(ec.SECP256R1())
    ca = (
        x509.CertificateBuilder()
        .subject_name(name("sitl test CA"))
        .issuer_name(name("sitl test CA"))
        .public_key(ca_key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now - datetime.timedelta(minutes=5))
        .not_valid_after(now + datetime.timedelta(days=1))
        .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
        .add_extension(
            x509.KeyUsage(
                digital_signature=True,
                content_commitment=False,
                key_encipherment=False,
                data_encipherment=False,
                key_agreement=False,
                key_cert_sign=True,
                crl_sign=True,
                encipher_only=False,
                decipher_only=False,
            ),
            critical=True,
        )
        .sign(ca_key, hashes.SHA256())
    )

    def leaf(cn: str, usage: x509.ObjectIdentifier, server: bool) -> tuple[Any, Any]:
        key = ec.generate_private_key(ec.SECP256R1())
        builder = (
            x509.CertificateBuilder()
            .subject_name(name(cn))
            .issuer_name(ca.subject)
            .public_key(key.public_key())
            .serial_number(x509.random_serial_number())
            .not_valid_before(now - datetime.timedelta(minutes=5))
            .not_valid_after(now + datetime.timedelta(days=1))
            .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
            .add_extension(x509.ExtendedKeyUsage([usage]), critical=False)
        )
        if server:
            builder = builder.add_extension(
                x509.SubjectAlternativeName(
                    [
                        x509.DNSName("localhost"),
                        x509.IPAddress(ipaddress.ip_address("127.0.0.1")),
                    ]
                ),
                critical=False,
            )
        return builder.sign(ca_key, hashes.SHA256()), key

    server_cert, server_key = leaf("localhost", ExtendedKeyUsageOID.SERVER_AUTH, True)
    client_cert, client_key = leaf("sitl-client", ExtendedKeyUsageOID.CLIENT_AUTH, False)
    return TlsFiles(
        ca=write_cert(ca, directory / "ca.pem"),
        server_cert=write_cert(server_cert, directory / "server.pem"),
        server_key=write_key(server_key, directory / "server.key"),
        client_cert=write_cert(client_cert, directory / "client.pem"),
        client_key=write_key(client_key, directory / "client.key"),
    )


class Broker:
    """mosquitto on 127.0.0.1:<ephemeral port> with the users, ACL and TLS given."""

    def __init__(
        self,
        directory: Path,
        *,
        users: dict[str, str] | None = None,
        acl: str | None = None,
        tls: TlsFiles | None = None,
        require_certificate: bool = False,
    ) -> None:
        """Write the files; ``users`` name -> password (None: anonymous allowed)."""
        self.directory = directory
        directory.mkdir(parents=True, exist_ok=True)
        self.port = free_port()
        self.log_path = directory / "mosquitto.log"
        self.db_path = directory / "mosquitto.db"
        self.process: subprocess.Popen[bytes] | None = None
        lines = [
            "per_listener_settings false",
            "persistence true",
            f"persistence_location {directory}/",
            "persistence_file mosquitto.db",
            "autosave_on_changes true",
            "autosave_interval 1",
            f"log_dest file {self.log_path}",
            "log_type all",
            "connection_messages true",
        ]
        if os.geteuid() == 0:
            lines.append("user root")  # else mosquitto drops to user mosquitto: no tmp access
        if users is None:
            lines.append("allow_anonymous true")
        else:
            lines.append("allow_anonymous false")
            passwd = directory / "passwd"
            passwd.write_text("")
            for user, password in users.items():
                subprocess.run(
                    [MOSQUITTO_PASSWD, "-b", str(passwd), user, password],
                    check=True,
                    capture_output=True,
                )
            lines.append(f"password_file {passwd}")
        if acl is not None:
            (directory / "acl").write_text(acl)
            lines.append(f"acl_file {directory / 'acl'}")
        lines.append(f"listener {self.port} 127.0.0.1")
        if tls is not None:
            lines += [
                f"cafile {tls.ca}",
                f"certfile {tls.server_cert}",
                f"keyfile {tls.server_key}",
                f"require_certificate {'true' if require_certificate else 'false'}",
            ]
        self.config_path = directory / "mosquitto.conf"
        self.config_path.write_text("\n".join(lines) + "\n")

    def start(self) -> "Broker":
        """Run mosquitto and wait until it accepts connections (on the same port each time)."""
        assert self.process is None, "already running"
        self.process = subprocess.Popen(
            [MOSQUITTO, "-c", str(self.config_path)],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
        )
        deadline = time.monotonic() + START_TIMEOUT_S
        while True:
            if self.process.poll() is not None:
                err = self.process.stderr.read().decode() if self.process.stderr else ""
                self.process = None
                raise RuntimeError(f"mosquitto exited at start: {err}\n{self.log()}")
            try:
                with socket.create_connection(("127.0.0.1", self.port), timeout=0.5):
                    return self
            except OSError:
                if time.monotonic() > deadline:
                    self.stop()
                    raise RuntimeError(
                        f"mosquitto not accepting on {self.port}\n{self.log()}"
                    ) from None
                time.sleep(POLL_S)

    def kill(self) -> None:
        """SIGKILL (a crash: nothing flushed) and wait for the exit."""
        if self.process is not None:
            self.process.send_signal(signal.SIGKILL)
            self.process.wait(10)
            self.process = None

    def stop(self) -> None:
        """Terminate (SIGTERM) and wait."""
        if self.process is not None:
            self.process.terminate()
            try:
                self.process.wait(10)
            except subprocess.TimeoutExpired:  # pragma: no cover - a stuck broker
                self.process.kill()
                self.process.wait(10)
            self.process = None

    def wait_saved(self, text: str, timeout_s: float = 10.0) -> None:
        """Wait until the persistence file holds ``text`` (e.g. a persistent client's id)."""
        wait_for(
            lambda: self.db_path.exists() and text.encode() in self.db_path.read_bytes(),
            timeout_s,
            f"mosquitto to save {text!r}",
        )

    def log(self) -> str:
        """The broker's log so far."""
        return self.log_path.read_text(errors="replace") if self.log_path.exists() else ""

    def __enter__(self) -> "Broker":
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()


@dataclass(frozen=True)
class Heard:
    """One message a Listener received: topic, JSON payload, retain flag, wall time [s]."""

    topic: str
    payload: Any
    retain: bool
    wall_s: float


class Listener:
    """A paho client (its own thread) that subscribes and keeps every message it hears.

    It reconnects by itself (after 50-200 ms) when the broker goes away; with
    ``persistent`` its session (QoS 1 subscriptions, queued messages) outlives it.
    """

    def __init__(
        self,
        broker: Broker,
        topics: list[str],
        *,
        user: str | None = None,
        password: str | None = None,
        client_id: str = "",
        persistent: bool = False,
        tls: TlsFiles | None = None,
        client_certificate: bool = True,
    ) -> None:
        """Connect and subscribe (QoS 1) to ``topics``; wait with ``wait_subscribed``."""
        self.messages: list[Heard] = []
        self.connects = 0
        self.connack: list[Any] = []
        self._lock = threading.Lock()
        self._subscribed = threading.Event()
        self._topics = topics
        self.client_id = client_id
        self.client = paho.Client(
            paho.CallbackAPIVersion.VERSION2,
            client_id=client_id,
            clean_session=not persistent,
        )
        if user is not None:
            self.client.username_pw_set(user, password)
        if tls is not None:
            self.client.tls_set(
                ca_certs=str(tls.ca),
                certfile=str(tls.client_cert) if client_certificate else None,
                keyfile=str(tls.client_key) if client_certificate else None,
            )
        self.client.reconnect_delay_set(0.05, 0.2)
        self.client.on_connect = self._on_connect
        self.client.on_subscribe = self._on_subscribe
        self.client.on_message = self._on_message
        self.client.connect_async("127.0.0.1", broker.port, keepalive=10)
        self.client.loop_start()

    def _on_connect(self, client: Any, userdata: Any, flags: Any, reason: Any, props: Any) -> None:
        self.connack.append(reason)
        if reason.is_failure:
            return
        self.connects += 1
        self._subscribed.clear()
        client.subscribe([(t, 1) for t in self._topics])

    def _on_subscribe(self, *args: Any) -> None:
        self._subscribed.set()

    def _on_message(self, client: Any, userdata: Any, message: Any) -> None:
        try:
            payload = json.loads(message.payload)
        except ValueError:
            payload = message.payload
        with self._lock:
            self.messages.append(Heard(message.topic, payload, message.retain, time.monotonic()))

    def wait_subscribed(self, timeout_s: float = 10.0) -> None:
        """Wait until the subscriptions are acknowledged."""
        if not self._subscribed.wait(timeout_s):
            raise AssertionError(f"listener not subscribed within {timeout_s} s: {self.connack}")

    def heard(self, topic_suffix: str = "") -> list[Heard]:
        """The messages so far whose topic ends with ``topic_suffix``."""
        with self._lock:
            return [m for m in self.messages if m.topic.endswith(topic_suffix)]

    def publish(self, topic: str, payload: Any, qos: int = 1, timeout_s: float = 10.0) -> None:
        """Publish ``payload`` (JSON-encoded unless bytes/str) and wait for it to be sent."""
        data = payload if isinstance(payload, bytes | str) else json.dumps(payload)
        info = self.client.publish(topic, data, qos=qos)
        info.wait_for_publish(timeout_s)

    def close(self) -> None:
        """Disconnect and stop the thread."""
        self.client.disconnect()
        self.client.loop_stop()
