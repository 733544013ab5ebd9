"""Joining a Ray cluster by address (``dogwalk train --ray``, ``dogwalk study --ray``): refused at once
when nothing answers there, since ``ray.init`` would otherwise retry its connection for minutes.

Needs no Ray (the check is a TCP connection to the head's port; for ``auto``, Ray where installed says where
its local cluster is), so it sits beside the RLlib package, not in it.
"""

from __future__ import annotations

import socket
from typing import Any, Final

__all__ = ["check_reachable", "init_ray"]

#: How long a head's port may take to accept a connection (s): a head on this machine or the LAN takes
#: milliseconds, so this only bounds how long a wrong address takes to be refused.
CONNECT_TIMEOUT_S: Final[float] = 5.0


def check_reachable(address: str | None, option: str = "--ray") -> None:
    """Refuse an address of the form ``[ray://]HOST:PORT`` that takes no TCP connection (ConnectionError)
    or that is not of that form (ValueError); ``auto`` as the local cluster Ray would find (none, or one
    that no longer answers: ConnectionError); None and ``local`` are Ray's own and pass."""
    if address is None or address in ("", "local"):
        return
    shown = repr(address)
    if address == "auto":
        address = _local_cluster(option)
        if address is None:
            return
        shown = f"auto (the local cluster at {address})"
    host, sep, port = address.split("://", 1)[-1].rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ValueError(f"{option} must be 'auto' or a Ray head's HOST:PORT (e.g. 127.0.0.1:6379), got {address!r}")
    try:
        with socket.create_connection((host.strip("[]"), int(port)), timeout=CONNECT_TIMEOUT_S):
            pass
    except OSError as exc:
        raise ConnectionError(f"{option} {shown}: no Ray cluster answers there ({exc.strerror or exc}); start "
                              "one with `ray start --head`, or give its head's address") from None


def _local_cluster(option: str) -> str | None:
    """The HOST:PORT that ``ray.init(address="auto")`` would join (``RAY_ADDRESS``, or the cluster that
    ``ray start --head`` recorded); ConnectionError where there is none; None where this Ray cannot say."""
    try:
        from ray._private.services import canonicalize_bootstrap_address_or_die
    except ImportError:  # a private helper: without it, ray.init's own check (init_ray) speaks
        return None
    try:
        return str(canonicalize_bootstrap_address_or_die("auto"))
    except ConnectionError:
        raise ConnectionError(_NO_LOCAL.format(option=option)) from None


_NO_LOCAL = ("{option} auto: no Ray cluster runs on this machine; start one with `ray start --head`, or give a "
             "head's HOST:PORT")


def init_ray(address: str | None, option: str = "--ray", **kwargs: Any) -> None:
    """``ray.init(address=address, **kwargs)``, with Ray's "no running instance" for ``auto`` said in this
    tool's words (Ray's names its own ``--address`` flag)."""
    import ray

    try:
        ray.init(address=address, **kwargs)
    except ConnectionError as exc:
        if address != "auto" or "Could not find any running Ray instance" not in str(exc):
            raise
        raise ConnectionError(_NO_LOCAL.format(option=option)) from None
