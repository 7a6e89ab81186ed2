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

Peers of a listening UDP endpoint that stay silent for ``PEER_TIMEOUT_S`` of wall
time are forgotten (they come back when they talk again); network timing is wall
time, the simulation's is not this module's business.
"""

import errno
import socket
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from bridge.mavlink.dialect import mavlink
from bridge.mavlink.url import LinkUrlError, parse_link_url

if TYPE_CHECKING:
    from bridge.mavlink.signing import Signer

RECV_BYTES = 65536
# A burst (a ground station's parameter or mission traffic, a fuzzer) waits here while the
# simulation steps: 1 MiB holds thousands of frames (the kernel may cap it: rmem_max).
UDP_RECEIVE_BUFFER_BYTES = 1 << 20
MAX_READS_PER_POLL = 256  # datagrams (or TCP reads) per endpoint per poll: bounded work
PEER_TIMEOUT_S = 30.0  # wall seconds of silence before a udpin peer is forgotten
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
    it has sent one).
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
    ) -> None:
        """Open the socket(s) of ``url`` (OSError if it cannot bind); ``signer``: signed links."""
        self.url = url if isinstance(url, EndpointUrl) else EndpointUrl.parse(url)
        self.signer = signer
        self.system_id = system_id
        self.component_id = component_id
        self.peers: list[Peer] = []
        self.malformed = 0
        self.unknown = 0
        self.signature_rejected = 0  # unsigned (and not allowed so) or badly signed frames
        self.send_dropped = 0
        self.connections = 0
        self._sock: socket.socket | None = None
        self._next_connect_s = 0.0
        kind = self.url.kind
        if kind in ("udpin", "udpout"):
            sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, UDP_RECEIVE_BUFFER_BYTES)
            sock.setblocking(False)
            if kind == "udpin":
                sock.bind((self.url.host, self.url.port))
            else:
                sock.bind(("0.0.0.0" if self.url.host != "127.0.0.1" else "127.0.0.1", 0))
                self.peers.append(self._peer((self.url.host, self.url.port)))
            self._sock = sock
        elif kind == "tcpin":
            sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            sock.bind((self.url.host, self.url.port))
            sock.listen(TCP_BACKLOG)
            sock.setblocking(False)
            self._sock = sock

    def _peer(self, address: tuple[str, int], conn: socket.socket | None = None) -> Peer:
        mav = _new_mav(self.system_id, self.component_id)
        if self.signer is not None:
            self.signer.attach(mav)
        return Peer(self, address, mav, conn)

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
            self._parse(peer, data, out)
        if self.url.kind == "udpin":
            self._forget_silent()
        return out

    def _udp_peer(self, address: tuple[str, int]) -> Peer:
        for peer in self.peers:
            if peer.address == address:
                return peer
        peer = self._peer(address)  # (on udpout: a reply from elsewhere, spoken to as well)
        self.peers.append(peer)
        self.connections += 1
        return peer

    def _forget_silent(self) -> None:
        now = time.monotonic()
        if any(now - p.last_heard_s > PEER_TIMEOUT_S for p in self.peers):
            for peer in self.peers:
                if now - peer.last_heard_s > PEER_TIMEOUT_S:
                    self._forget(peer)
            self.peers = [p for p in self.peers if now - p.last_heard_s <= PEER_TIMEOUT_S]

    def _accept(self) -> None:
        assert self._sock is not None
        for _ in range(TCP_BACKLOG):
            try:
                conn, address = self._sock.accept()
            except (BlockingIOError, InterruptedError):
                return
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
        code = conn.connect_ex((self.url.host, self.url.port))
        if code not in (0, errno.EINPROGRESS):
            conn.close()
            return
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.peers.append(self._peer((self.url.host, self.url.port), conn))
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
            peer.system_id = message.get_srcSystem()
            peer.component_id = message.get_srcComponent()
            out.append((peer, message))

    # --- writing
    def send(
        self, message: Any, peer: Peer | None = None, sink: Callable[[bytes], None] | None = None
    ) -> int:
        """Send ``message`` to ``peer`` (None: every peer); the frames go to ``sink`` too.

        Returns the number of peers it was sent to.
        """
        targets = self.peers if peer is None else [peer]
        sent = 0
        for target in list(targets):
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


def open_endpoints(
    urls: list[str], system_id: int, component_id: int, signer: "Signer | None" = None
) -> list[Endpoint]:
    """Open every URL (ValueError or OSError naming the URL; none left open then)."""
    opened: list[Endpoint] = []
    try:
        for url in urls:
            try:
                opened.append(Endpoint(url, system_id, component_id, signer))
            except OSError as exc:
                raise OSError(f"endpoint {url!r}: {exc.strerror or exc}") from exc
    except BaseException:
        for endpoint in opened:
            endpoint.close()
        raise
    return opened
