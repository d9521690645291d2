"""The meshcat server never outlives its parent, and stops cleanly on every stop signal.

Each test starts real processes and waits on conditions (process gone, no port held by the
server's session) with generous deadlines; nothing depends on how fast the machine is.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap

import pytest

from mmrbd.viz import MeshcatServer

from .processes import alive, meshcat_server_child, port_of, session_ports, stopped, wait_until


@pytest.mark.parametrize("sig", ["SIGINT", "SIGTERM", "SIGHUP"])
def test_server_stops_cleanly_on(sig):
    server = MeshcatServer()
    try:
        ports = [port_of(server.web_url), port_of(server.zmq_url)]
        assert set(ports) <= session_ports(server.pid)
        os.kill(server.pid, getattr(signal, sig))
        assert server.proc.wait(timeout=120) == 0  # its handler ran: a clean exit
        wait_until(lambda: stopped(server.pid, ports), f"ports {ports} to be free")
    finally:
        server.stop()


# A parent that starts a server, reports the server's pid and URLs, and waits to be killed.
PARENT = textwrap.dedent("""
    import sys, threading, time
    from mmrbd.viz import MeshcatServer
    box = []
    def start():
        box.append(MeshcatServer())
    if sys.argv[1] == "thread":  # started from a thread that stays alive: no PDEATHSIG
        threading.Thread(target=start, daemon=True).start()
        while not box:
            time.sleep(0.01)
    else:
        start()
    s = box[0]
    print(s.pid, s.web_url, s.zmq_url, flush=True)
    while True:
        time.sleep(3600)
""")

# A parent that runs the server module itself with the given options.
RAW_PARENT = textwrap.dedent("""
    import os, subprocess, sys, time
    opts = [a.replace("PARENT", str(os.getpid())) for a in sys.argv[1:]]
    proc = subprocess.Popen([sys.executable, "-m", "mmrbd._meshcat_server", *opts],
                            stdout=subprocess.PIPE, text=True, start_new_session=True)
    urls = [proc.stdout.readline().split("=", 1)[1].strip() for _ in range(2)]
    print(proc.pid, urls[1], urls[0], flush=True)
    while True:
        time.sleep(3600)
""")


def _kill_parent_and_wait(script: str, *args: str) -> None:
    parent = subprocess.Popen([sys.executable, "-c", script, *args], stdout=subprocess.PIPE,
                              text=True)
    server = -1
    try:
        pid, web, zmq = parent.stdout.readline().split()
        server = int(pid)
        ports = [port_of(web), port_of(zmq)]
        assert meshcat_server_child(parent.pid) == server
        assert set(ports) <= session_ports(server)
        parent.kill()  # SIGKILL: no handler, no atexit; only the server's watch can act
        parent.wait(timeout=120)
        wait_until(lambda: stopped(server, ports), "the orphaned server to exit")
    finally:
        if parent.poll() is None:
            parent.kill()
            parent.wait()
        if server > 0 and alive(server):
            os.kill(server, signal.SIGKILL)


def test_server_exits_when_its_parent_is_killed():
    _kill_parent_and_wait(PARENT, "main")


def test_server_started_from_a_thread_exits_when_its_parent_is_killed():
    _kill_parent_and_wait(PARENT, "thread")


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux's")
def test_parent_death_signal_alone_stops_the_server():
    _kill_parent_and_wait(RAW_PARENT, "--pdeathsig")


def test_parent_pid_poll_alone_stops_the_server():
    _kill_parent_and_wait(RAW_PARENT, "--parent", "PARENT")


def test_server_whose_parent_is_already_gone_does_not_start():
    proc = subprocess.run([sys.executable, "-m", "mmrbd._meshcat_server", "--parent", "1"],
                          capture_output=True, text=True, timeout=120, check=False)
    if os.getpid() == 1:  # pragma: no cover - then pid 1 IS the server's parent
        pytest.skip("this test process is pid 1")
    assert proc.returncode == 0 and "web_url" not in proc.stdout


def test_interrupt_while_the_server_starts_stops_it():
    """KeyboardInterrupt inside MeshcatServer() (library use, no handlers): the half-started
    server is stopped before the exception leaves the constructor."""
    script = textwrap.dedent("""
        import os, signal, sys, threading
        from mmrbd import viz
        seen = []
        real = viz.MeshcatServer._read_urls
        def interrupted(self, timeout):  # the signal lands while we wait for the server
            seen.append(self.pid)
            print(self.pid, flush=True)
            os.kill(os.getpid(), signal.SIGINT)
            real(self, timeout)
        viz.MeshcatServer._read_urls = interrupted
        try:
            viz.MeshcatServer()
        except KeyboardInterrupt:  # stopped and reaped already, while we still run?
            print("interrupted", "alive" if os.path.exists(f"/proc/{seen[0]}") else "gone")
    """)
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         timeout=120, check=False).stdout.split()
    assert out[1:] == ["interrupted", "gone"]
    server = int(out[0])
    wait_until(lambda: stopped(server), "the half-started server to exit")
