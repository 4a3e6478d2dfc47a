"""A MAVLink 2 endpoint on a UDP socket, shared by the vehicle and the ground link.

Each UDP datagram is parsed on its own, with a fresh parser in robust mode: a truncated
frame, a bad checksum or random bytes in one datagram never swallow the frames of the
next one, and nothing the peer sends can raise out of :meth:`UdpLink.receive`. Frames that
do not decode (bad CRC, unknown message id, bad length) are counted, not returned.

Sockets are bound to 127.0.0.1 only.
"""

from __future__ import annotations

import contextlib
import errno
import select
import socket
import time
from collections.abc import Callable
from dataclasses import dataclass

from suav_sitl.errors import UserError
from suav_sitl.sitl.mav import mavlink

HOST = "127.0.0.1"
#: Upper bound on the datagrams read in one call, so a flood cannot starve the caller.
MAX_DATAGRAMS_PER_CALL = 512
RECEIVE_BUFFER = 1 << 20  # [bytes] asked for on the vehicle's socket
_MAX_DATAGRAM = 65535
#: [bytes] the most that :meth:`UdpLink.send_packed` puts in one datagram: under the
#: loopback and Ethernet MTU (1500 bytes less the IP and UDP headers), so none is fragmented.
DATAGRAM_PAYLOAD = 1400

Address = tuple[str, int]


class PortBusyError(UserError):
    """The UDP port is already in use (exit status 2)."""


class LinkError(UserError):
    """The vehicle did not answer, or refused (exit status 2)."""


@dataclass
class LinkCounters:
    datagrams_in: int = 0
    datagrams_out: int = 0
    messages_in: int = 0
    messages_out: int = 0
    bad_frames: int = 0  # bad CRC, bad length, bad prefix
    unknown_ids: int = 0
    send_errors: int = 0


#: ``observer(direction, message, raw_frame, address)`` with direction "rx" or "tx".
FrameObserver = Callable[[str, object, bytes, Address], None]


def free_udp_port(host: str = HOST) -> int:
    """A UDP port that was free a moment ago on ``host`` (for starting a child SITL)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind((host, 0))
        return probe.getsockname()[1]


#: MAVLink signing time: units of 10 us since 2015-01-01 00:00:00 UTC.
_SIGNING_EPOCH = 1_420_070_400


def signing_timestamp(now: float | None = None) -> int:
    """The MAVLink 2 signing timestamp of ``now`` (``time.time()``)."""
    return int(((time.time() if now is None else now) - _SIGNING_EPOCH) * 100_000)


def signing_key(text: str) -> bytes:
    """The 32-byte key of ``--signing-key``: 64 hex digits as they are, any other text as
    its SHA-256 (as MAVProxy's ``signing setup`` makes a key of a passphrase)."""
    import hashlib

    text = text.strip()
    if not text:
        raise UserError("--signing-key must not be empty")
    try:
        key = bytes.fromhex(text)
    except ValueError:
        key = b""
    return key if len(key) == 32 else hashlib.sha256(text.encode()).digest()


class UdpLink:
    """One MAVLink 2 system/component on a UDP socket.

    ``UdpLink.server(port)`` binds the port (the vehicle); ``UdpLink.client(port)`` binds an
    ephemeral port and talks to ``port`` (a ground station). ``send`` packs with this link's
    ids and sequence numbers; ``receive`` returns ``(message, address)`` pairs.
    """

    def __init__(self, sock: socket.socket, system: int, component: int, peer: Address | None):
        self.sock = sock
        self.sock.setblocking(False)
        self.peer = peer
        self.mav = mavlink.MAVLink(None, srcSystem=system, srcComponent=component)
        self.counters = LinkCounters()
        self.observers: list[FrameObserver] = []
        self.closed = False

    # -- construction ----------------------------------------------------------------------
    @classmethod
    def server(cls, port: int, system: int, component: int, host: str = HOST) -> UdpLink:
        """Bind ``host:port``. A port in use raises :class:`PortBusyError`."""
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        with contextlib.suppress(OSError):  # room for bursts (the kernel may cap it)
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RECEIVE_BUFFER)
        try:
            sock.bind((host, port))
        except OSError as error:
            sock.close()
            if error.errno in (errno.EADDRINUSE, errno.EACCES):
                reason = "in use" if error.errno == errno.EADDRINUSE else "not permitted"
                raise PortBusyError(f"UDP port {host}:{port} is {reason}") from None
            raise UserError(f"cannot bind UDP {host}:{port}: {error.strerror}") from None
        return cls(sock, system, component, None)

    @classmethod
    def client(cls, port: int, system: int, component: int, host: str = HOST) -> UdpLink:
        """An ephemeral local port whose default destination is ``host:port``."""
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.bind((host, 0))
        return cls(sock, system, component, (host, port))

    @property
    def address(self) -> Address:
        return self.sock.getsockname()

    def close(self) -> None:
        if not self.closed:
            self.closed = True
            self.sock.close()

    def __enter__(self) -> UdpLink:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- sending ---------------------------------------------------------------------------
    def pack(self, message) -> bytes:
        """Encode ``message`` with this link's ids and the next sequence number."""
        frame = message.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) % 256
        return frame

    def send(self, message, to: Address | list[Address] | None = None) -> bytes:
        """Send ``message`` to one address, a list of addresses, or the default peer."""
        frame = self.pack(message)
        targets = [self.peer] if to is None else (to if isinstance(to, list) else [to])
        for address in targets:
            if address is None:
                continue
            self.send_frame(frame, address)
            for observer in self.observers:
                observer("tx", message, frame, address)
        self.counters.messages_out += 1
        return frame

    def pack_counted(self, message) -> bytes:
        """:meth:`pack`, counted as a message sent (``counters.messages_out``)."""
        self.counters.messages_out += 1
        return self.pack(message)

    def send_packed(self, packed: list[tuple[object, bytes]], address: Address) -> None:
        """Send packed (message, frame) pairs to ``address``, together in as few datagrams of
        at most :data:`DATAGRAM_PAYLOAD` bytes as they fit (a UDP datagram may carry several
        MAVLink frames; pymavlink, MAVProxy and MAVSDK read them all)."""
        datagram = b""
        for message, frame in packed:
            if datagram and len(datagram) + len(frame) > DATAGRAM_PAYLOAD:
                self.send_frame(datagram, address)
                datagram = b""
            datagram += frame
            for observer in self.observers:
                observer("tx", message, frame, address)
        if datagram:
            self.send_frame(datagram, address)

    def send_frame(self, frame: bytes, address: Address) -> None:
        """Send raw bytes (already a frame, or anything at all) to ``address``."""
        try:
            self.sock.sendto(frame, address)
            self.counters.datagrams_out += 1
        except OSError:
            # A full buffer or an unreachable peer: UDP may drop, and so may we.
            self.counters.send_errors += 1

    # -- receiving -------------------------------------------------------------------------
    def wait(self, timeout: float) -> bool:
        """Wait up to ``timeout`` seconds for a datagram; True when one is ready."""
        if self.closed:
            time.sleep(max(timeout, 0.0))
            return False
        ready, _, _ = select.select([self.sock], [], [], max(timeout, 0.0))
        return bool(ready)

    def receive(self, timeout: float = 0.0, limit: int = MAX_DATAGRAMS_PER_CALL):
        """Messages that arrive within ``timeout`` [s]: a list of ``(message, address)``.

        Returns as soon as at least one datagram was read (reading everything already queued,
        up to ``limit`` datagrams). Undecodable frames are counted and dropped.
        """
        out = []
        if not self.wait(timeout):
            return out
        for _ in range(limit):
            try:
                data, address = self.sock.recvfrom(_MAX_DATAGRAM)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:
                # ECONNREFUSED from an earlier send to a closed port, and the like.
                continue
            self.counters.datagrams_in += 1
            for message in self._parse(data):
                out.append((message, address))
                self.counters.messages_in += 1
                for observer in self.observers:
                    observer("rx", message, bytes(message.get_msgbuf()), address)
        return out

    # -- signing ---------------------------------------------------------------------------
    @property
    def signed(self) -> bool:
        """Whether this link signs what it sends and refuses unsigned frames."""
        return self.mav.signing.secret_key is not None

    def sign(self, key: bytes, link_id: int = 0) -> None:
        """Sign every frame sent (MAVLink 2 signing, the 32-byte secret ``key``) and refuse
        every frame received that is unsigned or wrongly signed."""
        if len(key) != 32:
            raise ValueError("a MAVLink signing key has 32 bytes")
        signing = self.mav.signing
        signing.secret_key = bytes(key)
        signing.link_id = link_id
        signing.sign_outgoing = True
        signing.timestamp = signing_timestamp()
        signing.allow_unsigned_callback = lambda mav, msg_id: False

    def _parse(self, data: bytes) -> list:
        parser = mavlink.MAVLink(None)
        parser.robust_parsing = True
        messages = []
        signing = self.mav.signing
        if self.signed:
            parser.signing = signing  # one state: the streams' timestamps persist
            before, bad = dict(signing.stream_timestamps), signing.badsig_count
        try:
            parsed = parser.parse_buffer(data) or []
        except Exception:  # noqa: BLE001 - hostile input must never escape
            self.counters.bad_frames += 1
            return messages
        if self.signed and signing.badsig_count != bad:
            # pymavlink moves a stream's timestamp before it checks the signature: a forged
            # frame from the future would lock out the real sender. Drop the whole datagram.
            signing.stream_timestamps = before
            self.counters.bad_frames += 1
            return messages
        for message in parsed:
            msg_id = message.get_msgId()
            if msg_id == mavlink.MAVLINK_MSG_ID_BAD_DATA:
                self.counters.bad_frames += 1
            elif msg_id < 0:
                self.counters.unknown_ids += 1
            else:
                messages.append(message)
        return messages
