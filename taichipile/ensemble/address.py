"""A dask scheduler address, checked and probed before the dask client touches it.

The client itself hangs on a listener that accepts and says nothing (past its timeout),
reads an HTTP reply's first eight bytes as a frame length (3 EiB), gives tracebacks for
``tls://`` (no security configuration) and ``ucx://`` (no ucx-py), and stalls 10 s on a
malformed address. Here: the address is parsed (``tcp://HOST:PORT`` or ``HOST:PORT``), a
TCP connection is made within the timeout, and the peer must send what a dask listener
sends first, unasked: an 8-byte little-endian length of a small handshake message.
"""

from __future__ import annotations

import socket
import struct
import time

HANDSHAKE_MAX_BYTES = 1 << 20  # a scheduler's handshake is a few hundred bytes
UNSUPPORTED = {
    "tls": "a tls:// scheduler needs a security configuration this program does not take",
    "ucx": "a ucx:// scheduler needs the ucx-py package and UCX networking",
    "inproc": "an inproc:// scheduler lives in another process's memory",
    "ws": "websocket schedulers are not supported",
    "wss": "websocket schedulers are not supported",
}


class SchedulerAddressError(ValueError):
    """The address is malformed, of an unsupported kind, or no dask scheduler answers there."""


def parse(address: str) -> tuple[str, int]:
    """(host, port) of ``tcp://HOST:PORT`` (or ``HOST:PORT``); IPv6 hosts in brackets."""
    text = address.strip() if isinstance(address, str) else ""
    scheme, sep, rest = text.partition("://")
    if not sep:
        scheme, rest = "tcp", text
    if scheme in UNSUPPORTED:
        raise SchedulerAddressError(
            f"--scheduler {address!r}: {UNSUPPORTED[scheme]}; use tcp://HOST:PORT"
        )
    host, colon, port = rest.rpartition(":")
    host = host[1:-1] if host.startswith("[") and host.endswith("]") else host
    ok = (
        scheme == "tcp"
        and colon
        and host
        and port.isdigit()
        and 0 < int(port) < 65536
        and not any(c.isspace() or c in "/[]@?#" for c in host)
    )
    if not ok:
        raise SchedulerAddressError(
            f"--scheduler {address!r} is malformed: expected tcp://HOST:PORT, PORT in 1-65535"
        )
    return host, int(port)


def probe(address: str, timeout: float) -> None:
    """Raise SchedulerAddressError unless a dask listener answers at ``address`` within
    ``timeout`` seconds (connect plus its first message's length), all bounded in time."""
    host, port = parse(address)
    deadline = time.monotonic() + timeout
    try:
        sock = socket.create_connection((host, port), timeout=timeout)
    except socket.gaierror as e:
        raise SchedulerAddressError(f"--scheduler {address!r}: unknown host ({e})") from None
    except OSError as e:
        why = "timed out" if isinstance(e, TimeoutError) else (e.strerror or type(e).__name__)
        raise SchedulerAddressError(
            f"no dask scheduler answered at {address} within {timeout:g} s ({why})"
        ) from None
    with sock:
        head = _read_head(sock, deadline, address, timeout)
    (length,) = struct.unpack("<Q", head)
    if not 0 < length <= HANDSHAKE_MAX_BYTES:
        raise SchedulerAddressError(
            f"{address} is not a dask scheduler: something else answers there "
            f"(its first bytes {head!r} are no dask handshake)"
        )


def _read_head(sock: socket.socket, deadline: float, address: str, timeout: float) -> bytes:
    head = b""
    while len(head) < 8:  # bounded: each recv waits at most until the deadline
        left = deadline - time.monotonic()
        if left <= 0:
            break
        sock.settimeout(left)
        try:
            chunk = sock.recv(8 - len(head))
        except (TimeoutError, OSError):
            break
        if not chunk:
            raise SchedulerAddressError(
                f"{address} is not a dask scheduler: it closed the connection without a word"
            )
        head += chunk
    if len(head) < 8:
        raise SchedulerAddressError(
            f"{address} accepted the connection but no dask scheduler spoke within "
            f"{timeout:g} s (another kind of server?)"
        )
    return head
