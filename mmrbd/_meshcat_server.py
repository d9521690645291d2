"""A meshcat server listening on the loopback interface only: ``python -m mmrbd._meshcat_server``.

meshcat's own ``meshcat-server`` binds its HTTP/websocket port on all interfaces; this one passes
``address="127.0.0.1"`` to tornado. It prints ``zmq_url=…`` and ``web_url=…`` like meshcat's.

Lifetime: SIGINT, SIGTERM and SIGHUP stop it cleanly (sockets closed, exit 0). With
``--parent PID`` it also exits when that process is gone: at once through Linux's
``PR_SET_PDEATHSIG`` (with ``--pdeathsig``; the kernel sends SIGTERM when the thread that
started us ends, so the parent asks for it only from its main thread), and in any case within
about a second through a poll of ``os.getppid()`` (we are re-parented when our parent dies).
"""

from __future__ import annotations

import argparse
import ctypes
import ctypes.util
import os
import signal
import sys
from collections.abc import Sequence
from typing import Any

HOST = "127.0.0.1"
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
PR_SET_PDEATHSIG = 1  # <linux/prctl.h>
POLL_MS = 250


def parent_death_signal(signum: int = signal.SIGTERM) -> bool:
    """Ask Linux to send ``signum`` when our parent (thread) dies; False where unsupported."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        return bool(libc.prctl(PR_SET_PDEATHSIG, int(signum), 0, 0, 0) == 0)
    except (OSError, AttributeError):
        return False


def _bridge_class() -> Any:
    from meshcat.servers.zmqserver import ZMQWebSocketBridge

    class LoopbackBridge(ZMQWebSocketBridge):
        """ZMQWebSocketBridge whose web server binds to 127.0.0.1."""

        def make_app(self) -> Any:
            app = super().make_app()
            listen = app.listen

            def loopback_listen(port: int, **kwargs: Any) -> Any:
                kwargs["address"] = HOST
                return listen(port, **kwargs)

            app.listen = loopback_listen
            return app

    return LoopbackBridge


def _exit_now(signum: int, frame: object) -> None:
    raise SystemExit(0)


def main(argv: Sequence[str] | None = None) -> None:
    p = argparse.ArgumentParser(prog="python -m mmrbd._meshcat_server")
    p.add_argument("--parent", type=int, help="exit when this process (our parent) is gone")
    p.add_argument("--pdeathsig", action="store_true",
                   help="also ask the kernel for SIGTERM when the parent dies (Linux)")
    args = p.parse_args(argv)
    # the parent holds the stop signals while it spawns us, and the mask is inherited
    signal.pthread_sigmask(signal.SIG_UNBLOCK, STOP_SIGNALS)
    for s in STOP_SIGNALS:  # until the event loop runs: stop at once
        signal.signal(s, _exit_now)
    if args.pdeathsig:
        parent_death_signal(signal.SIGTERM)
    if args.parent is not None and os.getppid() != args.parent:
        return  # the parent died before we could watch it
    bridge = _bridge_class()(host=HOST)
    loop = bridge.ioloop
    for s in STOP_SIGNALS:
        loop.asyncio_loop.add_signal_handler(s, loop.stop)
    if args.parent is not None:
        from tornado.ioloop import PeriodicCallback

        def check_parent() -> None:
            if os.getppid() != args.parent:
                loop.stop()

        PeriodicCallback(check_parent, POLL_MS).start()
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    try:
        bridge.run()
    finally:
        bridge.zmq_stream.close()
        bridge.zmq_socket.close(linger=0)


if __name__ == "__main__":
    main()
    sys.exit(0)
