"""Callback targets the service may POST to (no server-side request forgery).

A ``subscriber`` URI is checked twice: when the job is submitted (a refusal
is a 422 that names the reason) and again when the callback is sent, on the
addresses the name resolves to *then*; the request goes to the checked
address itself (the URL's name kept in ``Host`` and for TLS), so a DNS answer
that changes in between (DNS rebinding) cannot send it elsewhere. Redirects
are not followed.

Refused unless the operator allows the host (``DELINEATE_CALLBACK_ALLOW_HOSTS``):
addresses that are loopback, link-local, private (RFC 1918, unique-local,
shared CGN), multicast, unspecified or reserved, in any spelling (decimal,
octal or hex IPv4, IPv4-mapped or -translated IPv6, since the check is made on
what the name resolves to). The service's own port on a local address is
refused even for an allowed host, so a job cannot call the API that made it.
"""

from __future__ import annotations

import ipaddress
import socket
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from urllib.parse import urlsplit

IPAddress = ipaddress.IPv4Address | ipaddress.IPv6Address
IPNetwork = ipaddress.IPv4Network | ipaddress.IPv6Network

_SHARED = ipaddress.ip_network("100.64.0.0/10")  # carrier-grade NAT (not "private" to Python before 3.13)


class CallbackRefused(ValueError):
    """A callback URL the service will not POST to; the message says why."""


@dataclass(frozen=True)
class Target:
    """A checked callback: the URL to connect to (an address), the Host header and TLS name."""

    url: str
    host_header: str
    server_name: str
    address: str


def _plain(address: IPAddress) -> IPAddress:
    """The IPv4 address inside an IPv4-mapped / -compatible / NAT64 IPv6 address, else the address."""
    if isinstance(address, ipaddress.IPv6Address):
        if address.ipv4_mapped is not None:
            return address.ipv4_mapped
        if address.sixtofour is not None:
            return address.sixtofour
        if address.teredo is not None:
            return address.teredo[1]
        packed = address.packed
        if packed[:12] == b"\0" * 12 and packed[12:] != b"\0\0\0\0" and packed[12:] != b"\0\0\0\1":
            return ipaddress.IPv4Address(packed[12:])  # IPv4-compatible ::a.b.c.d
        if address in ipaddress.ip_network("64:ff9b::/96"):
            return ipaddress.IPv4Address(packed[12:])
    return address


def why_not_public(address: IPAddress) -> str | None:
    """Why `address` is not a public unicast address (None when it is)."""
    a = _plain(address)
    if a.is_unspecified:
        return "an unspecified address"
    if a.is_loopback:
        return "a loopback address"
    if a.is_link_local:
        return "a link-local address"
    if a.is_multicast:
        return "a multicast address"
    if isinstance(a, ipaddress.IPv4Address) and a in _SHARED:
        return "a private address"
    if a.is_private:
        return "a private address"
    if a.is_reserved or not a.is_global:
        return "a reserved address"
    return None


def _networks(allowed: Iterable[str]) -> tuple[set[str], list[IPNetwork]]:
    names: set[str] = set()
    nets: list[IPNetwork] = []
    for entry in allowed:
        text = entry.strip().lower().rstrip(".")
        if not text:
            continue
        try:
            nets.append(ipaddress.ip_network(text.strip("[]"), strict=False))
        except ValueError:
            names.add(text)
    return names, nets


def resolve(host: str, port: int) -> list[IPAddress]:
    """Every address `host` resolves to (an address literal in any spelling resolves to itself)."""
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
    except (socket.gaierror, UnicodeError, OSError) as err:
        raise CallbackRefused(f"the host {host!r} does not resolve ({err})") from err
    out: list[IPAddress] = []
    for info in infos:
        text = str(info[4][0]).split("%", 1)[0]
        addr = ipaddress.ip_address(text)
        if addr not in out:
            out.append(addr)
    if not out:
        raise CallbackRefused(f"the host {host!r} does not resolve")
    return out


def _is_literal(host: str) -> bool:
    try:
        ipaddress.ip_address(host)
    except ValueError:
        return False
    return True


def _local_addresses() -> set[IPAddress]:
    out: set[IPAddress] = set()
    for name in {socket.gethostname(), socket.getfqdn()}:
        try:
            for info in socket.getaddrinfo(name, None):
                out.add(ipaddress.ip_address(str(info[4][0]).split("%", 1)[0]))
        except (socket.gaierror, UnicodeError, OSError, ValueError):
            continue
    return out


def check_callback_url(
    url: str,
    *,
    allow_hosts: Sequence[str] = (),
    own_ports: Iterable[int] = (),
) -> Target:
    """Check `url` as a callback target and pin it to a checked address.

    Raises
    ------
    CallbackRefused
        The scheme is not http(s), the host does not resolve, or it resolves to an address
        that is not public (and the host is not allowed), or to the service itself.
    """
    try:
        parts = urlsplit(url)
        port = parts.port
    except ValueError as err:
        raise CallbackRefused(f"not a valid URL: {err}") from err
    if parts.scheme not in ("http", "https"):
        raise CallbackRefused(f"the scheme {parts.scheme!r} is not http or https")
    host = (parts.hostname or "").rstrip(".")
    if not host:
        raise CallbackRefused("the URL has no host")
    if parts.username is not None or parts.password is not None:
        raise CallbackRefused("the URL must not carry a user name or password")
    port = port or (443 if parts.scheme == "https" else 80)
    addresses = resolve(host, port)
    names, nets = _networks(allow_hosts)
    named = host.lower() in names
    own = set(own_ports)
    local: set[IPAddress] | None = None
    for address in addresses:
        if port in own:
            plain = _plain(address)
            if plain.is_loopback or plain.is_unspecified:
                raise CallbackRefused(f"{host}:{port} is this service itself")
            local = _local_addresses() if local is None else local
            if plain in local or address in local:
                raise CallbackRefused(f"{host}:{port} is this service itself")
        reason = why_not_public(address)
        if reason is None or named or any(_plain(address) in n or address in n for n in nets):
            continue
        where = f"{host} is" if _is_literal(host) else f"{host} resolves to {address},"
        raise CallbackRefused(
            f"{where} {reason}; callbacks go to public addresses only "
            "(an operator can allow a host with DELINEATE_CALLBACK_ALLOW_HOSTS)"
        )
    address = addresses[0]
    literal = f"[{address}]" if isinstance(address, ipaddress.IPv6Address) else str(address)
    netloc = f"{literal}:{port}"
    pinned = parts._replace(netloc=netloc).geturl()
    default = 443 if parts.scheme == "https" else 80
    host_header = parts.hostname or host
    if ":" in host_header:
        host_header = f"[{host_header}]"
    if parts.port and parts.port != default:
        host_header = f"{host_header}:{parts.port}"
    return Target(url=pinned, host_header=host_header, server_name=host, address=str(address))


def url_port(url: str) -> int | None:
    """The port of `url` (its scheme's default when not given)."""
    parts = urlsplit(url)
    try:
        return parts.port or {"http": 80, "https": 443}.get(parts.scheme)
    except ValueError:
        return None
