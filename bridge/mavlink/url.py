"""Link URLs in pymavlink's form, ``SCHEME:HOST:PORT``: one parser for every MAVLink link.

Each link names the schemes it takes and those that listen:

| link                                         | schemes                             | port 0    |
|----------------------------------------------|-------------------------------------|-----------|
| the vehicle's endpoints (mavlink.endpoints)  | udpout udpin udp tcpin tcp          | listeners |
| a recording streamed to a ground station     | udpout udp udpin udpbcast tcp tcpin | never     |
| ``sitl autopilot --connect`` (the simulator) | tcp                                 | never     |

The host is everything between the first and the last colon and may not be empty;
the port is decimal digits, 1..65535, or 0 (bind any free port) for a scheme that
listens where the link allows it. The MQTT broker's ``mqtt[s]://user:pass@host``
is another form (bridge.mqtt.url, parsed with urllib).

A host may be a name: ``resolve_ipv4`` gives the address a socket binds or sends
to (so that ``localhost`` is loopback, and a reply from the resolved address is
known as the same peer), ``is_loopback`` whether it stays on this machine.
"""

import ipaddress
import socket
from collections.abc import Collection
from dataclasses import dataclass
from enum import Enum

PORT_MAX = 65535


class UrlProblem(Enum):
    """What is wrong with a URL: its form (scheme, colons), its host, or its port."""

    FORM = "form"
    HOST = "host"
    PORT = "port"


class LinkUrlError(ValueError):
    """A URL that does not parse: ``problem`` says what is wrong, the text says how."""

    def __init__(self, problem: UrlProblem, reason: str) -> None:
        """``reason``: a phrase to follow the URL it is about."""
        super().__init__(reason)
        self.problem = problem


@dataclass(frozen=True)
class LinkUrl:
    """A parsed ``SCHEME:HOST:PORT``."""

    scheme: str
    host: str
    port: int

    def __str__(self) -> str:
        """The URL back."""
        return f"{self.scheme}:{self.host}:{self.port}"


def _form(schemes: Collection[str]) -> str:
    if len(schemes) == 1:
        return f"{next(iter(schemes))}:HOST:PORT"
    return f"SCHEME:HOST:PORT with SCHEME one of {', '.join(schemes)}"


def parse_link_url(
    text: str, schemes: Collection[str], any_port_schemes: Collection[str] = ()
) -> LinkUrl:
    """``SCHEME:HOST:PORT`` with a SCHEME of ``schemes`` -> LinkUrl; LinkUrlError if not.

    Port 0 (any free port) is accepted for the schemes in ``any_port_schemes`` only
    (the listening ones, where the link binds); elsewhere the port is 1..65535.
    """
    scheme, sep, rest = text.partition(":")
    host, sep2, port_text = rest.rpartition(":")
    if not sep or not sep2 or scheme not in schemes:
        raise LinkUrlError(UrlProblem.FORM, f"expected {_form(schemes)}")
    if not host:
        raise LinkUrlError(UrlProblem.HOST, "no host")
    lowest = 0 if scheme in any_port_schemes else 1
    if not port_text.isdigit() or not 0 <= int(port_text) <= PORT_MAX:
        raise LinkUrlError(UrlProblem.PORT, f"port must be {lowest}..{PORT_MAX}, got {port_text!r}")
    port = int(port_text)
    if port < lowest:
        raise LinkUrlError(UrlProblem.PORT, f"{scheme} needs the port to send to, got 0")
    return LinkUrl(scheme, host, port)


def resolve_ipv4(host: str) -> str:
    """The IPv4 address of ``host`` (a name, or an address as it is); LinkUrlError if none.

    The links are IPv4 sockets (AF_INET), so a name that resolves to IPv6 only
    (or not at all) is refused here rather than at the first send.
    """
    try:
        infos = socket.getaddrinfo(host, None, socket.AF_INET, socket.SOCK_DGRAM)
    except (socket.gaierror, UnicodeError) as error:
        reason = error.strerror if isinstance(error, socket.gaierror) else str(error)
        raise LinkUrlError(UrlProblem.HOST, f"host {host!r} does not resolve: {reason}") from None
    return str(infos[0][4][0])


def is_loopback(address: str) -> bool:
    """Whether the IPv4 ``address`` is this machine's loopback (127.0.0.0/8)."""
    return ipaddress.ip_address(address).is_loopback
