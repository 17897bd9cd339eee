"""The ``--listen`` endpoints of ``mocapctl serve``: ``tcp://``, ``ws://`` and ``osc://``."""

from __future__ import annotations

from dataclasses import dataclass, field
from urllib.parse import parse_qsl

from hal.errors import DeviceError
from hal.registry import split_host_port
from mocapctl.serve.errors import ServeError

SCHEMES = ("tcp", "ws", "osc")
PROFILES = ("vmc",)  # what an osc:// endpoint speaks
VMC_PORT = 39539  # the VMC protocol's usual receiver port


@dataclass(frozen=True)
class Endpoint:
    scheme: str  # tcp, ws or osc
    host: str
    port: int  # 0: any free port (tcp, ws)
    options: dict = field(default_factory=dict)

    def url(self, port: int | None = None) -> str:
        """The endpoint as ``--print-address`` prints it, with the real ``port`` once bound."""
        host = f"[{self.host}]" if ":" in self.host else self.host
        query = "&".join(f"{k}={v}" for k, v in self.options.items())
        return f"{self.scheme}://{host}:{self.port if port is None else port}" + (f"?{query}" if query else "")

    @property
    def loopback(self) -> bool:
        from mocapctl.addresses import is_loopback

        return is_loopback(self.host)


def parse_endpoint(text: str) -> Endpoint:
    """``"tcp://127.0.0.1:0"`` -> Endpoint; ServeError (exit 2) naming what would work."""
    scheme, sep, rest = str(text).partition("://")
    scheme = scheme.lower()
    if not sep or scheme not in SCHEMES:
        raise ServeError(f"--listen {text!r}: expected tcp://HOST:PORT, ws://HOST:PORT or "
                         f"osc://HOST:PORT?profile=vmc")
    netloc, _, query = rest.partition("?")
    options = dict(parse_qsl(query, keep_blank_values=True))
    default_port = VMC_PORT if scheme == "osc" else None
    try:
        host, port = split_host_port(netloc, f"--listen {scheme}", default_port)
    except DeviceError as e:
        raise ServeError(str(e)) from None
    if scheme == "osc":
        profile = options.setdefault("profile", "vmc")
        unknown = sorted(set(options) - {"profile"})
        if profile not in PROFILES or unknown:
            raise ServeError(f"--listen {text!r}: an osc:// endpoint takes ?profile=vmc only")
        if port == 0:
            raise ServeError(f"--listen {text!r}: an osc:// endpoint is where bundles are sent; "
                             "it needs the receiver's port (VMC: 39539)")
    elif options:
        raise ServeError(f"--listen {text!r}: a {scheme}:// endpoint takes no options")
    return Endpoint(scheme, host, port, options)
