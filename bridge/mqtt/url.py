"""The MQTT link's settings: ``mqtt[s]://[user:pass@]host:port[/prefix]`` and the TLS files.

``parse_mqtt_url`` turns the URL into an ``MqttConfig``; a bad URL is a ValueError that
names what is wrong. Topics are ``<prefix>/<vehicle>/<kind>`` (see bridge/mqtt/telemetry.py):
the prefix is the URL's path (default ``sitl``, several levels allowed: ``fleet/sitl``),
the vehicle is ``vehicle<SYSID>`` (``vehicle1``) unless named.

The password is kept out of every text this module makes: ``repr(config)`` and
``config.redacted_url`` show ``***`` in its place, so a config can be logged. A user
without a password in the URL takes ``$SITL_MQTT_PASSWORD`` (so it need not stand on a
command line, where ``ps`` shows it).
"""

import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import unquote, urlsplit

# IANA service names "mqtt" (1883) and "secure-mqtt" (8883).
DEFAULT_PORT = 1883
DEFAULT_TLS_PORT = 8883
DEFAULT_PREFIX = "sitl"
PASSWORD_ENV = "SITL_MQTT_PASSWORD"
# A topic level of ours: no MQTT wildcards (+ #), no separator, no NUL (MQTT 3.1.1 §4.7).
_LEVEL = re.compile(r"^[^/+#\x00]+$")


def default_vehicle(sysid: int = 1) -> str:
    """The vehicle's topic level for MAVLink system id ``sysid``: ``vehicle1``."""
    return f"vehicle{sysid}"


def check_topic_level(text: str, what: str) -> str:
    """``text`` if it is a valid topic level (ValueError naming ``what`` otherwise)."""
    if not _LEVEL.match(text):
        raise ValueError(f"{what} {text!r}: a topic level must be non-empty without / + # or NUL")
    return text


@dataclass(frozen=True)
class MqttConfig:
    """Where and how to connect, and under which topics to publish.

    ``ca_file`` (PEM) verifies the broker; ``cert_file``/``key_file`` (PEM) are the
    client certificate for brokers that require one. ``password`` never appears in repr.
    """

    host: str
    port: int = DEFAULT_PORT
    tls: bool = False
    username: str | None = None
    password: str | None = field(default=None, repr=False)
    prefix: str = DEFAULT_PREFIX
    vehicle: str = field(default_factory=default_vehicle)
    ca_file: Path | None = None
    cert_file: Path | None = None
    key_file: Path | None = None

    def __post_init__(self) -> None:
        """Check the prefix, vehicle, port and TLS files together."""
        for level in self.prefix.split("/"):
            check_topic_level(level, f"MQTT prefix {self.prefix!r}: level")
        check_topic_level(self.vehicle, "MQTT vehicle")
        if not 0 < self.port < 65536:
            raise ValueError(f"MQTT port {self.port}: must be 1..65535")
        if self.password is not None and self.username is None:
            raise ValueError("MQTT password without a user name")
        tls_files = {"CA": self.ca_file, "certificate": self.cert_file, "key": self.key_file}
        if not self.tls and any(f is not None for f in tls_files.values()):
            raise ValueError("MQTT TLS files (CA, certificate, key) need an mqtts:// URL")
        if (self.cert_file is None) != (self.key_file is None):
            raise ValueError("MQTT client certificate and key go together (give both)")
        for what, path in tls_files.items():
            if path is not None and not Path(path).is_file():
                raise ValueError(f"MQTT TLS {what} file {str(path)!r}: no such file")

    @property
    def topic_root(self) -> str:
        """``<prefix>/<vehicle>``: every topic of this vehicle starts with it."""
        return f"{self.prefix}/{self.vehicle}"

    def topic(self, kind: str) -> str:
        """The topic of one kind: ``<prefix>/<vehicle>/<kind>``."""
        return f"{self.topic_root}/{kind}"

    @property
    def redacted_url(self) -> str:
        """The URL with the password replaced by ``***`` (for logs)."""
        scheme = "mqtts" if self.tls else "mqtt"
        user = ""
        if self.username is not None:
            user = self.username + (":***" if self.password is not None else "") + "@"
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"{scheme}://{user}{host}:{self.port}/{self.prefix}"


def parse_mqtt_url(
    url: str,
    *,
    vehicle: str | None = None,
    ca_file: str | Path | None = None,
    cert_file: str | Path | None = None,
    key_file: str | Path | None = None,
    environ: dict[str, str] | None = None,
) -> MqttConfig:
    """The config of ``mqtt[s]://[user:pass@]host:port[/prefix]`` (module docstring).

    ``environ`` (default ``os.environ``) supplies ``SITL_MQTT_PASSWORD`` for a user
    given without a password. ValueError names the part of the URL that is wrong,
    without repeating the password.
    """
    env = os.environ if environ is None else environ
    try:
        parts = urlsplit(url)
        port = parts.port
    except ValueError as error:
        raise ValueError(f"MQTT URL {_redact(url)!r}: {error}") from None
    shown = _redact(url)
    if parts.scheme not in ("mqtt", "mqtts"):
        raise ValueError(f"MQTT URL {shown!r}: the scheme must be mqtt:// or mqtts://")
    if not parts.hostname:
        raise ValueError(f"MQTT URL {shown!r}: no host")
    if parts.query or parts.fragment or "?" in url or "#" in url:
        raise ValueError(
            f"MQTT URL {shown!r}: no ?query or #fragment is understood (nor # in a prefix)"
        )
    tls = parts.scheme == "mqtts"
    username = unquote(parts.username) if parts.username is not None else None
    password = unquote(parts.password) if parts.password is not None else None
    if username is not None and password is None:
        password = env.get(PASSWORD_ENV)
    prefix = parts.path.strip("/") or DEFAULT_PREFIX
    try:
        return MqttConfig(
            host=parts.hostname,
            port=port if port is not None else (DEFAULT_TLS_PORT if tls else DEFAULT_PORT),
            tls=tls,
            username=username,
            password=password,
            prefix=prefix,
            vehicle=vehicle if vehicle is not None else default_vehicle(),
            ca_file=Path(ca_file) if ca_file is not None else None,
            cert_file=Path(cert_file) if cert_file is not None else None,
            key_file=Path(key_file) if key_file is not None else None,
        )
    except ValueError as error:
        raise ValueError(f"MQTT URL {shown!r}: {error}") from None


def _redact(url: str) -> str:
    """``url`` with any ``:password@`` replaced by ``:***@``."""
    return re.sub(r"(//[^/@:]*):[^/@]*@", r"\1:***@", url)
