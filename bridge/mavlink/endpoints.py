"""MAVLink links to ground stations and SDKs: pymavlink-style URLs, non-blocking sockets.

| URL                | what it does                                                    |
|--------------------|-----------------------------------------------------------------|
| ``udpout:H:P``     | sends to H:P from an ephemeral port (PX4's 14550/14540 style)   |
| ``udpin:H:P``      | listens on H:P; every address that talks to it becomes a peer   |
| ``udp:H:P``        | the same as ``udpin`` (pymavlink's meaning)                     |
| ``tcpin:H:P``      | listens on H:P; every accepted connection is a peer             |
| ``tcp:H:P``        | connects to H:P (and again after a drop, at most once a second) |

Port 0 binds any free port (``Endpoint.local_address`` says which). Each peer has
its own MAVLink parser (a stream) and its own outgoing sequence numbers; frames are
MAVLink 2 (``ardupilotmega`` dialect, which includes ``common``). Frames that fail
to parse (bad CRC, truncated, junk bytes) are counted in ``Endpoint.malformed`` and
dropped (on UDP every datagram is parsed on its own: a frame cut short at its end is
malformed, never joined to the next datagram); frames with a message id the dialect
does not know are counted in ``Endpoint.unknown`` and dropped. Nothing here blocks:
sockets are non-blocking, a
send that would block is dropped and counted (``Endpoint.send_dropped``).

Who may join (bridge.mavlink.link_policy, issue 13's peer amplification): a peer that joins by
talking (any peer of ``udpin`` and ``tcpin``, and one that answers a ``udpout`` from
another address) counts against ``max_peers`` per endpoint (8 by default);
one more is refused and counted (``Endpoint.refused``), except that with signing on
it takes the place of the longest-silent peer that never sent a verified frame. Joined
peers silent for ``peer_timeout_s`` of wall time (30 s by default) are forgotten
(they come back when they talk again); the peer a URL names (``udpout``'s
destination, ``tcp``'s connection) is kept. With signing on, frames go only to peers
that have sent a frame whose signature verified (``Peer.verified``) and to the peer
the URL names; the rest are sent nothing. Network timing is wall time, the
simulation's is not this module's business.

Where sockets bind: names are resolved first (``localhost`` is 127.0.0.1); a listener
binds the address its URL names; ``udpout`` binds loopback for a loopback destination
and otherwise ``LinkPolicy.bind`` (``sitl fly --bind``), which must then be given
beyond loopback (``source_address``). ``exposure`` says which endpoints can be reached
from other machines, for the runner to say on stderr.
"""

import errno
import socket
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from bridge.mavlink.dialect import mavlink
from bridge.mavlink.link_policy import ANY_ADDRESS, DEFAULT_POLICY, LinkPolicy, source_address
from bridge.mavlink.url import LinkUrlError, is_loopback, parse_link_url, resolve_ipv4

if TYPE_CHECKING:
    from bridge.mavlink.signing import Signer

RECV_BYTES = 65536
# A burst (a ground station's parameter or mission traffic, a fuzzer) waits here while the
# simulation steps: 1 MiB holds thousands of frames (the kernel may cap it: rmem_max).
UDP_RECEIVE_BUFFER_BYTES = 1 << 20
MAX_READS_PER_POLL = 256  # datagrams (or TCP reads) per endpoint per poll: bounded work
TCP_RECONNECT_S = 1.0  # wall seconds between connection attempts of a tcp: endpoint
TCP_BACKLOG = 8
KINDS = ("udpout", "udpin", "udp", "tcpin", "tcp")
LISTENING_KINDS = ("udpin", "udp", "tcpin")  # port 0: any free port
UNKNOWN_ID_REASON = "unknown MAVLink message ID"  # pymavlink's text for a foreign id
SIGNATURE_REASON = "Invalid signature"  # pymavlink's text for an unsigned or badly signed frame


@dataclass(frozen=True)
class EndpointUrl:
    """A parsed URL: kind (one of KINDS, ``udp`` read as ``udpin``), host, port."""

    kind: str
    host: str
    port: int

    @classmethod
    def parse(cls, url: str) -> "EndpointUrl":
        """``KIND:HOST:PORT`` (bridge.mavlink.url) -> EndpointUrl; ValueError naming the URL."""
        try:
            parsed = parse_link_url(url, KINDS, LISTENING_KINDS)
        except LinkUrlError as error:
            raise ValueError(f"endpoint {url!r}: {error}") from None
        kind = "udpin" if parsed.scheme == "udp" else parsed.scheme
        return cls(kind, parsed.host, parsed.port)

    def __str__(self) -> str:
        """The URL back."""
        return f"{self.kind}:{self.host}:{self.port}"


@dataclass(eq=False)
class Peer:
    """One ground station or SDK on an endpoint: its parser/encoder and who it is.

    ``address``: the UDP address (host, port) or, on TCP, the remote address of
    ``conn``. ``system_id``/``component_id``: of the last frame it sent (None until
    it has sent one). ``joined``: it joined by talking (False: the peer the URL
    names). ``verified``: it has sent a frame whose signature verified.
    """

    endpoint: "Endpoint"
    address: tuple[str, int]
    mav: Any  # pymavlink MAVLink: this peer's parser and outgoing sequence
    conn: socket.socket | None = None
    system_id: int | None = None
    component_id: int | None = None
    last_heard_s: float = field(default_factory=time.monotonic)  # wall clock
    sent: int = 0
    received: int = 0
    joined: bool = True
    verified: bool = False

    def __str__(self) -> str:
        """``kind:host:port`` of the peer."""
        return f"{self.endpoint.url.kind}:{self.address[0]}:{self.address[1]}"


def _new_mav(system_id: int, component_id: int) -> Any:
    mav = mavlink.MAVLink(None, srcSystem=system_id, srcComponent=component_id)
    mav.robust_parsing = True
    return mav


def _reset_parser(mav: Any) -> None:
    """Drop what the parser holds of an unfinished frame."""
    mav.buf = bytearray()
    mav.buf_index = 0
    mav.expected_length = mavlink.HEADER_LEN_V1 + 2


class Endpoint:
    """One URL's socket(s) and peers; ``poll`` reads, ``send`` writes, never blocking."""

    def __init__(
        self,
        url: str | EndpointUrl,
        system_id: int,
        component_id: int,
        signer: "Signer | None" = None,
        policy: LinkPolicy = DEFAULT_POLICY,
    ) -> None:
        """Open the socket(s) of ``url``; ``signer``: signed links; ``policy``: who may join.

        ValueError naming the URL for a host that does not resolve or a ``udpout``
        beyond loopback without ``policy.bind``; OSError if it cannot bind.
        """
        self.url = url if isinstance(url, EndpointUrl) else EndpointUrl.parse(url)
        self.signer = signer
        self.policy = policy
        self.system_id = system_id
        self.component_id = component_id
        self.peers: list[Peer] = []
        self.malformed = 0
        self.unknown = 0
        self.signature_rejected = 0  # unsigned (and not allowed so) or badly signed frames
        self.send_dropped = 0
        self.connections = 0
        self.refused = 0  # datagrams and connections from peers over max_peers
        self._sock: socket.socket | None = None
        self._next_connect_s = 0.0
        kind = self.url.kind
        try:
            self._host = resolve_ipv4(self.url.host)
            source = source_address(self._host, policy.bind) if kind == "udpout" else ""
        except ValueError as error:
            raise ValueError(f"endpoint {str(self.url)!r}: {error}") from None
        if kind in ("udpin", "udpout"):
            sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, UDP_RECEIVE_BUFFER_BYTES)
            sock.setblocking(False)
            try:
                if kind == "udpin":
                    sock.bind((self._host, self.url.port))
                else:
                    sock.bind((source, 0))
            except OSError:
                sock.close()
                raise
            if kind == "udpout":
                self.peers.append(self._peer((self._host, self.url.port), joined=False))
            self._sock = sock
        elif kind == "tcpin":
            sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            sock.bind((self._host, self.url.port))
            sock.listen(TCP_BACKLOG)
            sock.setblocking(False)
            self._sock = sock

    def _peer(
        self, address: tuple[str, int], conn: socket.socket | None = None, joined: bool = True
    ) -> Peer:
        mav = _new_mav(self.system_id, self.component_id)
        if self.signer is not None:
            self.signer.attach(mav)
        return Peer(self, address, mav, conn, joined=joined)

    def streamed(self, peer: Peer) -> bool:
        """Whether frames go to ``peer``: unsigned links, the URL's peer, or a verified one."""
        return self.signer is None or peer.verified or not peer.joined

    def _room(self) -> bool:
        """Whether one more peer may join (making room with signing on: module docstring)."""
        joined = [p for p in self.peers if p.joined]
        if len(joined) < self.policy.max_peers:
            return True
        unverified = [p for p in joined if not p.verified]
        if self.signer is None or not unverified:
            self.refused += 1
            return False
        self._drop(min(unverified, key=lambda p: p.last_heard_s))
        return True

    def _forget(self, peer: Peer) -> None:
        if self.signer is not None:
            self.signer.detach(peer.mav)

    @property
    def local_address(self) -> tuple[str, int] | None:
        """The bound (host, port) of the listening or sending socket (None: tcp: unconnected)."""
        if self._sock is not None:
            return self._sock.getsockname()[:2]
        if self.peers and self.peers[0].conn is not None:
            return self.peers[0].conn.getsockname()[:2]
        return None

    def fileno_list(self) -> list[int]:
        """The descriptors worth a select() (listening socket and connections)."""
        fds = [self._sock.fileno()] if self._sock is not None else []
        fds.extend(p.conn.fileno() for p in self.peers if p.conn is not None)
        return fds

    # --- reading
    def poll(self) -> list[tuple[Peer, Any]]:
        """Every message that arrived since the last poll, with its peer (never blocks)."""
        kind = self.url.kind
        self._forget_silent()  # (first: their places are free for who talks now)
        if kind in ("udpin", "udpout"):
            return self._poll_udp()
        if kind == "tcpin":
            self._accept()
        else:
            self._connect()
        out: list[tuple[Peer, Any]] = []
        for peer in list(self.peers):
            self._poll_tcp(peer, out)
        return out

    def _poll_udp(self) -> list[tuple[Peer, Any]]:
        assert self._sock is not None
        out: list[tuple[Peer, Any]] = []
        for _ in range(MAX_READS_PER_POLL):
            try:
                data, address = self._sock.recvfrom(RECV_BYTES)
            except (BlockingIOError, InterruptedError):
                break
            except ConnectionRefusedError:
                continue  # an ICMP "port unreachable" from a peer that went away
            peer = self._udp_peer(address[:2])
            if peer is not None:
                self._parse(peer, data, out)
        return out

    def _udp_peer(self, address: tuple[str, int]) -> Peer | None:
        """The peer at ``address``, a new one if there is room (None: refused)."""
        for peer in self.peers:
            if peer.address == address:
                return peer
        if not self._room():
            return None
        peer = self._peer(address)  # (on udpout: a reply from elsewhere, spoken to as well)
        self.peers.append(peer)
        self.connections += 1
        return peer

    def _forget_silent(self) -> None:
        """Forget the joined peers silent for longer than the policy's timeout."""
        oldest = time.monotonic() - self.policy.peer_timeout_s
        for peer in [p for p in self.peers if p.joined and p.last_heard_s < oldest]:
            self._drop(peer)

    def _accept(self) -> None:
        assert self._sock is not None
        for _ in range(TCP_BACKLOG):
            try:
                conn, address = self._sock.accept()
            except (BlockingIOError, InterruptedError):
                return
            if not self._room():
                conn.close()
                continue
            conn.setblocking(False)
            conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            self.peers.append(self._peer(address[:2], conn))
            self.connections += 1

    def _connect(self) -> None:
        """tcp: keep one outgoing connection, retrying at most every TCP_RECONNECT_S."""
        if self.peers or time.monotonic() < self._next_connect_s:
            return
        self._next_connect_s = time.monotonic() + TCP_RECONNECT_S
        conn = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        conn.setblocking(False)
        code = conn.connect_ex((self._host, self.url.port))
        if code not in (0, errno.EINPROGRESS):
            conn.close()
            return
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.peers.append(self._peer((self._host, self.url.port), conn, joined=False))
        self.connections += 1

    def _poll_tcp(self, peer: Peer, out: list[tuple[Peer, Any]]) -> None:
        assert peer.conn is not None
        for _ in range(MAX_READS_PER_POLL):
            try:
                data = peer.conn.recv(RECV_BYTES)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:  # refused, reset: the peer is gone
                data = b""
            if not data:
                self._drop(peer)
                return
            self._parse(peer, data, out)

    def _drop(self, peer: Peer) -> None:
        if peer.conn is not None:
            peer.conn.close()
        if peer in self.peers:
            self._forget(peer)
            self.peers.remove(peer)

    def _parse(self, peer: Peer, data: bytes, out: list[tuple[Peer, Any]]) -> None:
        peer.last_heard_s = time.monotonic()
        try:
            messages = peer.mav.parse_buffer(data) or []
        except Exception:  # pymavlink raises on some malformed input despite robust mode
            self.malformed += 1
            return
        if peer.conn is None and peer.mav.buf_len() > 0:
            # UDP: a datagram holds whole frames; a partial one at its end is malformed and
            # must not swallow the next datagram (TCP streams keep it for the next read)
            self.malformed += 1
            _reset_parser(peer.mav)
        for message in messages:
            if message.get_type() == "BAD_DATA":
                reason = str(getattr(message, "reason", ""))
                if UNKNOWN_ID_REASON in reason:
                    self.unknown += 1
                elif SIGNATURE_REASON in reason:
                    self.signature_rejected += 1
                else:
                    self.malformed += 1
                continue
            peer.received += 1
            peer.verified = peer.verified or message.get_signed()
            peer.system_id = message.get_srcSystem()
            peer.component_id = message.get_srcComponent()
            out.append((peer, message))

    # --- writing
    def send(
        self, message: Any, peer: Peer | None = None, sink: Callable[[bytes], None] | None = None
    ) -> int:
        """Send ``message`` to ``peer`` (None: every peer); the frames go to ``sink`` too.

        Returns the number of peers it was sent to: with signing on, those that signed
        and the URL's own (``streamed``); the others are sent nothing.
        """
        targets = self.peers if peer is None else [peer]
        sent = 0
        for target in [t for t in targets if self.streamed(t)]:
            mav = target.mav
            frame = message.pack(mav)
            mav.seq = (mav.seq + 1) % 256
            if self._write(target, frame):
                target.sent += 1
                sent += 1
                if sink is not None:
                    sink(frame)
        return sent

    def _write(self, peer: Peer, frame: bytes) -> bool:
        try:
            if peer.conn is not None:
                written = peer.conn.send(frame)
                if written != len(frame):  # a partial frame would corrupt the stream
                    self._drop(peer)
                    return False
            else:
                assert self._sock is not None
                self._sock.sendto(frame, peer.address)
        except (BlockingIOError, InterruptedError):
            self.send_dropped += 1
            return False
        except OSError:
            if peer.conn is not None:
                self._drop(peer)
            else:
                self.send_dropped += 1
            return False
        return True

    def close(self) -> None:
        """Close every socket."""
        for peer in self.peers:
            if peer.conn is not None:
                peer.conn.close()
        self.peers = []
        if self._sock is not None:
            self._sock.close()
            self._sock = None


def exposure(endpoint: Endpoint) -> str | None:
    """A line saying that ``endpoint`` can be reached beyond loopback (None: it cannot)."""
    address = endpoint.local_address
    if address is None or is_loopback(address[0]):
        return None
    where = "every interface" if address[0] == ANY_ADDRESS else address[0]
    guard = "signed frames only" if endpoint.signer is not None else "unsigned: anyone"
    return (
        f"{endpoint.url} is reachable beyond loopback on {where} port {address[1]} "
        f"({guard} may command the vehicle; at most {endpoint.policy.max_peers} peers)"
    )


def open_endpoints(
    urls: list[str],
    system_id: int,
    component_id: int,
    signer: "Signer | None" = None,
    policy: LinkPolicy = DEFAULT_POLICY,
) -> list[Endpoint]:
    """Open every URL (ValueError or OSError naming the URL; none left open then)."""
    opened: list[Endpoint] = []
    try:
        for url in urls:
            try:
                opened.append(Endpoint(url, system_id, component_id, signer, policy))
            except OSError as exc:
                raise OSError(f"endpoint {url!r}: {exc.strerror or exc}") from exc
    except BaseException:
        for endpoint in opened:
            endpoint.close()
        raise
    return opened
