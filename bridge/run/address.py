"""``[HOST:]PORT`` of a listener or a destination given on the command line.

``--web 8080``, ``--web 0.0.0.0:8080``, ``--flightgear 5503``: a bare port means
loopback (127.0.0.1, nothing reachable from other machines unasked, README:
Security); port 0 asks the system for a free one (the tests' ephemeral ports).
"""

from bridge.mavlink.link_policy import LOOPBACK

MAX_PORT = 65535


def parse_host_port(text: str, option: str) -> tuple[str, int]:
    """``[HOST:]PORT`` -> (host, port); a ValueError naming ``option`` when it is not one."""
    host, sep, port_text = text.strip().rpartition(":")
    if not sep:
        host = LOOPBACK
    host = host.strip("[]") or LOOPBACK
    if not port_text.isdigit() or not 0 <= int(port_text) <= MAX_PORT:
        raise ValueError(f"{option} expects [HOST:]PORT with PORT in 0..{MAX_PORT}, got {text!r}")
    return host, int(port_text)
