"""Process and port probes for the viewer's lifetime tests (Linux /proc), and a condition wait.

Every check waits on a condition with a generous deadline; none depends on how fast the
machine is.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import TypeVar

T = TypeVar("T")


def wait_until(condition: Callable[[], T], what: str, timeout: float = 120.0) -> T:
    """Poll ``condition`` until it returns something truthy (returned); fail after timeout."""
    deadline = time.monotonic() + timeout
    while True:
        value = condition()
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")
        time.sleep(0.01)  # a poll interval, not a condition


def _stat(pid: int) -> list[str] | None:
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    return text[text.rindex(")") + 2:].split()  # fields after "pid (comm)"


def alive(pid: int) -> bool:
    """The process exists and is not a zombie."""
    st = _stat(pid)
    return st is not None and st[0] not in ("Z", "X")


def children(pid: int) -> list[int]:
    """Living processes whose parent is ``pid``."""
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            st = _stat(int(d.name))
            if st is not None and int(st[1]) == pid and st[0] not in ("Z", "X"):
                out.append(int(d.name))
    return out


def cmdline(pid: int) -> list[str]:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().decode().split("\0")
    except OSError:
        return []


def meshcat_server_child(pid: int) -> int | None:
    """The pid of the mmrbd meshcat server started by ``pid``, if it runs."""
    for c in children(pid):
        if "mmrbd._meshcat_server" in cmdline(c):
            return c
    return None


def _listening() -> dict[int, int]:
    """Socket inode → port of the TCP sockets in the LISTEN state (IPv4 and IPv6)."""
    out = {}
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            lines = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            f = line.split()
            if f[3] == "0A":  # TCP_LISTEN
                out[int(f[9])] = int(f[1].rsplit(":", 1)[1], 16)
    return out


def listening_ports() -> set[int]:
    """TCP ports listening on any local address."""
    return set(_listening().values())


def session_ports(sid: int) -> set[int]:
    """Ports listened on by processes of session ``sid``.

    The meshcat server runs in a session of its own (its id is the server's pid), so this
    finds its sockets, and those of anything that could have inherited them, and not those of
    other programs on the machine that happen to take the same port numbers later."""
    inodes = _listening()
    ports = set()
    for d in Path("/proc").iterdir():
        st = _stat(int(d.name)) if d.name.isdigit() else None
        if st is None or int(st[3]) != sid:
            continue
        try:
            fds = list((d / "fd").iterdir())
        except OSError:
            continue
        for fd in fds:
            try:
                link = os.readlink(fd)
            except OSError:
                continue
            if link.startswith("socket:[") and int(link[8:-1]) in inodes:
                ports.add(inodes[int(link[8:-1])])
    return ports


def port_of(url: str) -> int:
    """The port of http://127.0.0.1:7000/static/ or tcp://127.0.0.1:6000."""
    return int(url.split("://", 1)[1].split("/", 1)[0].rsplit(":", 1)[1])


def stopped(server: int, ports: Iterable[int] = ()) -> bool:
    """The server process is gone, and no process of its session listens on any port (in
    particular not on ``ports``, which it printed)."""
    held = session_ports(server)
    return not alive(server) and not held and not set(ports) & held
