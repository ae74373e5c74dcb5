"""The loopback rule, in one place: every socket the project listens on or
connects to, and every viewer it streams to, is on the loopback interface.

:func:`loopback_address` is the one check (the daemon's server and client,
the live teaching recording's viewer URL, and the servers of the
application use it); :data:`LOOPBACK` is the address the project's own
servers bind.
"""

from __future__ import annotations

import ipaddress

LOOPBACK = "127.0.0.1"
"""The address every server of the project listens on unless told another loopback one."""


def loopback_address(host: str | None) -> str | None:
    """The numeric loopback address ``host`` names (``"localhost"`` is
    127.0.0.1; any IPv4 127.x or IPv6 ::1 literal is itself), or None when it
    is not one (a name, ``0.0.0.0``, an outside address, None)."""
    if host == "localhost":
        return LOOPBACK
    try:
        address = ipaddress.ip_address(host)
    except ValueError:
        return None
    return str(address) if address.is_loopback else None
