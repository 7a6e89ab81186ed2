"""Who may join a vehicle's MAVLink link and where its sockets bind (issue 13).

Kept apart from bridge.mavlink.endpoints, which applies it, so that the CLI can
name the defaults without importing pymavlink. Exposure: a listener binds the
address its URL (or ``sitl fly --bind``) names; a ``udpout`` binds loopback for a
loopback destination and otherwise the explicit ``bind`` (``source_address``), so
that nothing is reachable from other machines unasked. Amplification: one
datagram from each of 1,000 ports once took the simulator from 4% to 97% CPU, each
port a peer sent the full telemetry set; ``max_peers`` bounds that per endpoint.
"""

from dataclasses import dataclass

from bridge.mavlink.url import is_loopback, resolve_ipv4

PEER_TIMEOUT_S = 30.0  # wall seconds of silence before a joined peer is forgotten
# Peers that may join one endpoint by talking: a ground station, an SDK, MAVProxy and
# its outputs, with room to spare (each one is sent a full telemetry set).
DEFAULT_MAX_PEERS = 8
LOOPBACK = "127.0.0.1"
ANY_ADDRESS = "0.0.0.0"  # every interface


@dataclass(frozen=True)
class LinkPolicy:
    """Who may join an endpoint and where its sockets bind (module docstring).

    ``bind``: the local address ``udpout`` sends from to a destination beyond loopback
    (``sitl fly --bind``; the loopback default refuses such a destination).
    ``max_peers``: peers that may join by talking, per endpoint. ``peer_timeout_s``:
    wall seconds of silence before a joined peer is forgotten.
    """

    bind: str = LOOPBACK
    max_peers: int = DEFAULT_MAX_PEERS
    peer_timeout_s: float = PEER_TIMEOUT_S

    def __post_init__(self) -> None:
        """Refuse a cap below one peer or a timeout that is not a positive number."""
        if self.max_peers < 1:
            raise ValueError(f"max peers must be at least 1, got {self.max_peers}")
        if not self.peer_timeout_s > 0.0:
            raise ValueError(f"peer timeout must be > 0 s, got {self.peer_timeout_s}")


DEFAULT_POLICY = LinkPolicy()


def source_address(destination: str, bind: str) -> str:
    """The local address a ``udpout`` to the IPv4 ``destination`` binds (``bind``: --bind).

    Loopback for a loopback destination, whatever ``bind``; beyond loopback ``bind``,
    which must then say so (ValueError if it is loopback: nothing is exposed unasked).
    """
    if is_loopback(destination):
        return LOOPBACK
    address = resolve_ipv4(bind)
    if is_loopback(address):
        raise ValueError(
            f"{destination} is beyond loopback: give --bind ADDRESS (the local address to "
            f"send from and hear on; {ANY_ADDRESS}: every interface) to expose the vehicle there"
        )
    return address
