"""Joining a Ray cluster by address (``dogwalk train --ray``, ``dogwalk study --ray``): refused at once
when nothing answers there, since ``ray.init`` would otherwise retry its connection for minutes.

Needs no Ray (the check is a TCP connection to the head's port; for ``auto``, Ray where installed says where
its local cluster is), so it sits beside the RLlib package, not in it.
"""

from __future__ import annotations

import os
import socket
from typing import Any, Final

__all__ = ["check_reachable", "init_ray"]

#: How long a head's port may take to accept a connection (s): a head on this machine or the LAN takes
#: milliseconds, so this only bounds how long a wrong address takes to be refused.
CONNECT_TIMEOUT_S: Final[float] = 5.0


def check_reachable(address: str | None, option: str = "--ray") -> None:
    """Refuse an address of the form ``[ray://]HOST:PORT`` that takes no TCP connection (ConnectionError)
    or that is not of that form (ValueError). ``auto`` is checked as ``ray.init`` reads it: the
    ``RAY_ADDRESS`` of the environment if that is of this form, else the cluster ``ray start --head``
    recorded on this machine (none, or one that no longer answers: ConnectionError). None, ``local`` and
    anything else Ray resolves itself pass, for ``ray.init`` to judge."""
    if address is None or address in ("", "local"):
        return
    shown = repr(address)
    if address == "auto":  # as ray.init reads it: RAY_ADDRESS if set, else the cluster `ray start` recorded here
        env = os.environ.get("RAY_ADDRESS", "").strip()
        if env in ("local", "auto"):  # Ray starts (or finds) one itself
            return
        found = env or _local_cluster(option)
        if found is None or not _host_port(found):
            return
        shown = f"auto (RAY_ADDRESS={env})" if env else f"auto (the cluster `ray start --head` recorded here, {found})"
        address = found
    if not _host_port(address):
        raise ValueError(f"{option} must be 'auto' or a Ray head's HOST:PORT (e.g. 127.0.0.1:6379), got {address!r}")
    host, _, port = address.split("://", 1)[-1].rpartition(":")
    try:
        with socket.create_connection((host.strip("[]"), int(port)), timeout=CONNECT_TIMEOUT_S):
            pass
    except OSError as exc:
        raise ConnectionError(f"{option} {shown}: no Ray cluster answers there ({exc.strerror or exc}); start "
                              "one with `ray start --head`, or give its head's address") from None


def _host_port(address: str) -> bool:
    """Whether ``address`` is ``[scheme://]HOST:PORT`` with a port in 1-65535."""
    host, sep, port = address.split("://", 1)[-1].rpartition(":")
    return bool(sep and host and port.isdigit() and 0 < int(port) < 65536)


def _local_cluster(option: str) -> str | None:
    """The HOST:PORT of the cluster ``ray start --head`` recorded on this machine (what ``ray.init(address=
    "auto")`` joins without ``RAY_ADDRESS``); ConnectionError where there is none; None where this Ray
    cannot say."""
    try:
        from ray._private.services import canonicalize_bootstrap_address_or_die
    except ImportError:  # a private helper: without it, ray.init's own check (init_ray) speaks
        return None
    try:
        return str(canonicalize_bootstrap_address_or_die("auto"))
    except ConnectionError:
        raise ConnectionError(_NO_LOCAL.format(option=option)) from None
    except ValueError:  # an address this helper cannot parse: ray.init's own check (init_ray) speaks
        return None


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
