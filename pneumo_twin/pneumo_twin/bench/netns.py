"""Hosts on one machine: Linux network namespaces joined by a bridge, for tests and benchmarks.

A ``HostNetwork`` makes one network namespace per host, each with a veth link to a bridge that
lives in a namespace of its own (the "switch"), an address in one private subnet, loopback up
and, unless told otherwise, a route for multicast (224.0.0.0/4) on its link, so that DDS
discovers across them as across the computers of a LAN. Nothing is added to the namespace of
the caller: the links are created inside the namespaces, so every packet stays in them.

Every namespace's name starts with ``PREFIX`` and the creator's pid; :func:`remove_leftovers`
deletes those of creators that are no longer running (a run killed before its clean-up).

Needs root (CAP_SYS_ADMIN, CAP_NET_ADMIN) and iproute2's ``ip``; :func:`unavailable_reason`
tells why namespaces cannot be made here.

Offers: HostNetwork, unavailable_reason, remove_leftovers, PREFIX, SUBNET.
"""

from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess

__all__ = ["HostNetwork", "unavailable_reason", "remove_leftovers", "PREFIX", "SUBNET"]

PREFIX = "pnthosts"
"""Start of the name of every namespace made here (followed by the creator's pid)."""
SUBNET = "10.213.13"
"""The private /24 of the hosts: host i (0-based) has ``SUBNET.(i+1)``."""
MULTICAST_ROUTE = "224.0.0.0/4"


def _ip(*args, check=True):
    result = subprocess.run(["ip", *args], capture_output=True, text=True, timeout=20)
    if check and result.returncode != 0:
        raise OSError(f"ip {' '.join(args)}: {result.stderr.strip() or result.returncode}")
    return result


def unavailable_reason():
    """Why network namespaces cannot be made here, or None when they can."""
    if os.geteuid() != 0:
        return "network namespaces need root (ip netns add), this runs as uid " \
               f"{os.geteuid()}"
    if shutil.which("ip") is None:
        return "iproute2's ip is not installed"
    probe = f"{PREFIX}{os.getpid()}-probe"
    made = _ip("netns", "add", probe, check=False)
    if made.returncode != 0:
        return f"ip netns add fails: {made.stderr.strip()}"
    _ip("netns", "del", probe, check=False)
    return None


def _namespaces():
    result = _ip("netns", "list", check=False)
    return [line.split()[0] for line in result.stdout.splitlines() if line.strip()]


def remove_leftovers():
    """Delete the namespaces of this module whose creating process is gone (and kill the
    processes still running in them).

    Returns
    -------
    list of str
        The names deleted.
    """
    removed = []
    for name in _namespaces():
        match = re.fullmatch(rf"{PREFIX}(\d+)-.+", name)
        if match is None:
            continue
        pid = int(match.group(1))
        try:
            os.kill(pid, 0)
            continue                  # its creator runs: not a leftover
        except ProcessLookupError:
            pass
        except PermissionError:
            continue
        for line in _ip("netns", "pids", name, check=False).stdout.split():
            try:                      # a process of the dead run, still in its namespace
                os.kill(int(line), signal.SIGKILL)
            except (ValueError, ProcessLookupError, PermissionError):
                pass
        _ip("netns", "del", name, check=False)
        removed.append(name)
    return removed


class HostNetwork:
    """Network namespaces ("hosts") joined by a bridge; a context manager that removes them.

    Parameters
    ----------
    hosts : sequence of str
        Host names (short: ``[a-z0-9]``); host i gets the address ``SUBNET.(i+1)``.
    multicast : bool
        Add the 224.0.0.0/4 route on each host's link (DDS's default discovery needs it;
        without it a host has no multicast at all, as on a network that does not carry it).
    tag : str
        Distinguishes several networks of one process (part of the namespace names).
    """

    def __init__(self, hosts, multicast=True, tag="n"):
        self.hosts = list(hosts)
        self.multicast = multicast
        self.base = f"{PREFIX}{os.getpid()}-{tag}"
        self.switch = f"{self.base}-sw"
        self.made = []

    def namespace(self, host):
        """Namespace name of ``host``."""
        return f"{self.base}-{host}"

    def address(self, host):
        """IPv4 address of ``host``."""
        return f"{SUBNET}.{self.hosts.index(host) + 1}"

    def addresses(self):
        return [self.address(h) for h in self.hosts]

    def _port(self, host):
        return f"p{self.hosts.index(host)}"

    def create(self):
        """Make the switch and the hosts; on any failure remove what was made and raise."""
        try:
            self._add(self.switch)
            _ip("-n", self.switch, "link", "add", "br0", "type", "bridge",
                "mcast_snooping", "0")
            _ip("-n", self.switch, "link", "set", "br0", "up")
            for host in self.hosts:
                ns, port = self.namespace(host), self._port(host)
                self._add(ns)
                _ip("-n", ns, "link", "add", "eth0", "type", "veth", "peer", "name", port,
                    "netns", self.switch)
                _ip("-n", ns, "addr", "add", f"{self.address(host)}/24", "dev", "eth0")
                _ip("-n", ns, "link", "set", "eth0", "up")
                _ip("-n", self.switch, "link", "set", port, "master", "br0")
                _ip("-n", self.switch, "link", "set", port, "up")
                if self.multicast:
                    _ip("-n", ns, "route", "add", MULTICAST_ROUTE, "dev", "eth0")
        except BaseException:
            self.remove()
            raise
        return self

    def _add(self, ns):
        _ip("netns", "add", ns)
        self.made.append(ns)
        _ip("-n", ns, "link", "set", "lo", "up")

    def set_link(self, host, up):
        """Take ``host``'s link down (its bridge port: the host keeps its address and routes,
        and loses the others, as when its cable is pulled) or up again."""
        _ip("-n", self.switch, "link", "set", self._port(host), "up" if up else "down")

    def command(self, host, *argv, env=None):
        """``argv`` run in ``host``: ``ip netns exec NS env K=V ... argv``."""
        prefix = ["ip", "netns", "exec", self.namespace(host)]
        if env:
            prefix += ["env", *(f"{k}={v}" for k, v in env.items())]
        return [*prefix, *map(str, argv)]

    def remove(self):
        """Delete every namespace made (their links go with them); idempotent."""
        for ns in reversed(self.made):
            _ip("netns", "del", ns, check=False)
        self.made = []

    def __enter__(self):
        return self.create()

    def __exit__(self, *exc):
        self.remove()
        return False
