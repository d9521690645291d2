"""A meshcat server listening on the loopback interface only: ``python -m mmrbd._meshcat_server``.

meshcat's own ``meshcat-server`` binds its HTTP/websocket port on all interfaces; this one passes
``address="127.0.0.1"`` to tornado. It prints ``zmq_url=…`` and ``web_url=…`` like meshcat's.
"""

from __future__ import annotations

import sys
from typing import Any

from meshcat.servers.zmqserver import ZMQWebSocketBridge

HOST = "127.0.0.1"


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


def main() -> None:
    bridge = LoopbackBridge(host=HOST)
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass
    sys.exit(0)


if __name__ == "__main__":
    main()
