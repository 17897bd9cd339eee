"""``mocapctl serve``: publish a device or a stream to network clients (``docs/network.md``).

``endpoints`` parses ``--listen`` values; ``server`` is the asyncio server (one
source thread, a bounded queue per client, tcp:// and ws://); ``vmc`` sends
the VMC protocol (OSC bundles over UDP) to an ``osc://`` receiver.
"""

from mocapctl.serve.endpoints import Endpoint, parse_endpoint
from mocapctl.serve.errors import ServeError, ServeRuntimeError
from mocapctl.serve.server import run

__all__ = ["Endpoint", "ServeError", "ServeRuntimeError", "parse_endpoint", "run"]
