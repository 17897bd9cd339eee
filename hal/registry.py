"""Which driver serves which URI scheme; ``open(uri)`` and ``query_drivers()``.

A device is named by a URI ``scheme:path?key=value&key=value``::

    bvh:data/walk.bvh
    aoa:take.aoa?hierarchy=markers.bvh
    synth:walk?frames=600&rate=60
    tcp://127.0.0.1:7000?reconnect=true

A network device names its address in the URL form ``scheme://HOST:PORT``:
the ``//`` is dropped from the path (``split_host_port`` reads the rest).

Built-in drivers are a plain dict of scheme -> ``"module:Class"``, imported
on first use (after imageio's plugin config). Third-party drivers register
in the entry-point group ``mocapctl.drivers`` (name = scheme, value =
``"package.module:DeviceClass"``); a built-in scheme cannot be taken over.

Errors keep apart what went wrong: an unknown scheme lists the known ones;
a driver whose library is missing says which library (``formats.errors.MissingLibraryError``,
as a format's, exit 1);
an unknown or malformed option lists the valid ones; a missing file names it.
"""

from __future__ import annotations

import importlib
import ipaddress
import socket
from dataclasses import dataclass
from urllib.parse import parse_qsl, unquote

from formats.errors import MissingLibraryError
from hal.errors import DeviceError

BUILTIN: dict[str, str] = {
    "bvh": "hal.drivers.files:BvhDevice",
    "aoa": "hal.drivers.files:AoaDevice",
    "synth": "hal.drivers.synth:SynthDevice",
    "trc": "hal.drivers.files:TrcDevice",
    "c3d": "hal.drivers.files:C3dDevice",
    "asf": "hal.drivers.files:AsfDevice",
    "tcp": "hal.drivers.net:TcpDevice",
    "ws": "hal.drivers.net:WsDevice",
    "vmc": "hal.drivers.vmc:VmcDevice",
}

ENTRY_POINT_GROUP = "mocapctl.drivers"


class DriverLoadError(DeviceError):
    """A plug-in driver's module failed at import, or is not a Device class: the installation,
    not the input, is at fault (exit 1). ``devices`` lists it with this error."""

    exit_code = 1


@dataclass(frozen=True)
class DriverInfo:
    """What ``query_drivers()`` reports about one driver, without opening a device."""

    scheme: str
    target: str  # "module:Class"
    origin: str  # "builtin" or the distribution that provides the plugin
    description: str = ""
    kind: str = ""
    path_help: str = ""
    realtime_capable: bool = True
    options: tuple = ()  # hal.options.Option, the common ones first
    error: str | None = None  # why the driver could not be loaded

    def to_dict(self) -> dict:
        return {"scheme": self.scheme, "driver": self.target, "origin": self.origin,
                "description": self.description, "kind": self.kind, "path": self.path_help,
                "realtime_capable": self.realtime_capable,
                "options": [{"name": o.name, "type": o.type_name, "default": o.default,
                             "help": o.help} for o in self.options],
                "error": self.error}


def _plugins() -> dict:
    from importlib.metadata import entry_points

    return {ep.name: ep for ep in entry_points(group=ENTRY_POINT_GROUP) if ep.name not in BUILTIN}


def schemes() -> list[str]:
    """Every scheme a URI may use, built-in and plug-in."""
    return sorted(set(BUILTIN) | set(_plugins()))


def _import(scheme: str, target: str):
    module_name, _, attr = target.partition(":")
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as e:
        # The driver's own module missing is a broken installation; anything
        # else missing is a library the driver needs.
        if e.name and not module_name.startswith(e.name):
            raise MissingLibraryError(f"{scheme}: the driver needs the Python package {e.name!r}, "
                                      f"which is not installed (pip install {e.name})") from None
        raise DeviceError(f"{scheme}: driver module {module_name!r} not found") from None
    except (Exception, SystemExit) as e:  # noqa: BLE001 - one broken plug-in must not break the rest
        raise DriverLoadError(f"{scheme}: the driver {target} failed to load: {describe_failure(e)}") \
            from None
    try:
        cls = getattr(module, attr)
    except AttributeError:
        raise DeviceError(f"{scheme}: {module_name} has no driver class {attr!r}") from None
    from hal.device import Device

    if not (isinstance(cls, type) and issubclass(cls, Device)):
        raise DriverLoadError(f"{scheme}: {target} is not a device driver (a hal.device.Device class)")
    return cls


def describe_failure(e: BaseException) -> str:
    """What a plug-in raised at import, briefly: ``RuntimeError: boom``, ``sys.exit(7)``."""
    from formats.errors import quote

    if isinstance(e, SystemExit):
        return f"it called sys.exit({e.code!r})"
    return f"{type(e).__name__}: {quote(str(e), marks=False)}"


def driver_class(scheme: str):
    """The Device subclass serving ``scheme``; DeviceError if none does."""
    scheme = scheme.lower()
    if scheme in BUILTIN:
        return _import(scheme, BUILTIN[scheme])
    plugins = _plugins()
    if scheme in plugins:
        ep = plugins[scheme]
        return _import(scheme, ep.value)
    raise DeviceError(f"unknown device scheme {scheme!r} (known: {', '.join(schemes())})")


def parse_uri(uri: str) -> tuple[str, str, dict[str, str]]:
    """``"synth:walk?frames=60"`` -> ``("synth", "walk", {"frames": "60"})``."""
    scheme, sep, rest = str(uri).partition(":")
    if not sep or not scheme or not scheme.replace("_", "").replace("-", "").isalnum():
        raise DeviceError(f"device {uri!r}: expected scheme:path (for example bvh:walk.bvh; "
                          f"schemes: {', '.join(schemes())})")
    path, _, query = rest.partition("?")
    if path.startswith("//"):  # scheme://HOST:PORT, the URL form of a network device
        path = path[2:]
    options: dict[str, str] = {}
    for key, value in parse_qsl(query, keep_blank_values=True):
        if key in options:
            raise DeviceError(f"device {uri!r}: option {key!r} given twice")
        options[key] = value
    if query and not options:
        raise DeviceError(f"device {uri!r}: cannot read the options {query!r} (expected key=value&...)")
    return scheme.lower(), unquote(path), options


def split_host_port(text: str, what: str = "device", default_port: int | None = None) -> tuple[str, int]:
    """``"127.0.0.1:7000"`` (or ``//127.0.0.1:7000``, ``[::1]:7000``) -> ``("127.0.0.1", 7000)``.

    A missing port is ``default_port`` (DeviceError if there is none); port 0
    means any free port. The host is required.
    """
    rest = text[2:] if text.startswith("//") else text
    rest = rest.rstrip("/")
    if rest.startswith("["):
        host, _, tail = rest[1:].partition("]")
        port = tail[1:] if tail.startswith(":") else None
    else:
        host, sep, port = rest.rpartition(":")
        if not sep:
            host, port = rest, None
    if not host:
        raise DeviceError(f"{what} {text!r}: expected HOST:PORT (for example 127.0.0.1:7000)")
    if not is_host(host, bracketed=rest.startswith("[")):
        from formats.errors import quote

        raise DeviceError(f"{what} {text!r}: {quote(host)} is no host name or address")
    if port in (None, ""):
        if default_port is None:
            raise DeviceError(f"{what} {text!r}: no port (expected HOST:PORT, for example {host}:7000)")
        return host, default_port
    if not port.isdigit() or not 0 <= int(port) <= 65535:
        raise DeviceError(f"{what} {text!r}: port {port!r} is not a number from 0 to 65535")
    return host, int(port)


def is_host(host: str, bracketed: bool = False) -> bool:
    """``host`` is one the resolver takes: an IPv6 address (``bracketed``: it was in ``[...]``),
    or a name or IPv4 address IDNA encodes (no empty label, none over 63 bytes: ``a..b`` made
    socket's lookup raise UnicodeError, an internal error)."""
    if bracketed or ":" in host:
        try:
            ipaddress.IPv6Address(host.split("%", 1)[0])
        except ValueError:
            return False
        return True
    try:
        host.encode("idna")
    except UnicodeError:
        return False
    return True


def resolve(host: str, port: int, kind: int = socket.SOCK_DGRAM) -> tuple[int, tuple]:
    """``(family, sockaddr)`` to reach (or bind) ``host``:``port``, the first getaddrinfo
    gives for that socket ``kind`` (UDP by default; ``socket.SOCK_STREAM`` for TCP): so a
    name is resolved once, at start, and a name that does not resolve is
    DeviceUnavailableError (exit 1), :func:`unresolved`'s line, that the caller prefixes
    with what it was opening (``serve``'s endpoints and the network devices share it)."""
    from hal.errors import DeviceUnavailableError

    try:
        family, _, _, _, sockaddr = socket.getaddrinfo(host, port, type=kind)[0]
    except (socket.gaierror, UnicodeError) as e:  # UnicodeError: a name IDNA cannot encode
        raise DeviceUnavailableError(unresolved(host, e)) from None
    return family, sockaddr


def unresolved(host: str, error: Exception) -> str:
    """What a name that does not resolve is called in every message (socket's own
    "[Errno -2] Name or service not known" names nothing)."""
    from formats.errors import quote

    why = getattr(error, "strerror", None) or "not a host name"
    return f"the name {quote(host)} does not resolve ({why})"


def open(uri: str, **options):  # noqa: A001 - hal.open, like io.open
    """Open the device a URI names, initialised (InitSystem done), ready to capture.

    Keyword ``options`` override those in the URI's query. Use it as a
    context manager to release it: ``with hal.open("bvh:walk.bvh") as dev: ...``.
    """
    scheme, path, query = parse_uri(uri)
    cls = driver_class(scheme)
    query.update(options)
    device = cls(path, **query)
    device.uri = str(uri)
    try:
        device.init()
    except BaseException:
        device.close()
        raise
    return device


def _describe(scheme: str, target: str, origin: str) -> DriverInfo:
    try:
        cls = _import(scheme, target)
    except (DeviceError, MissingLibraryError) as e:
        return DriverInfo(scheme, target, origin, error=str(e))
    return DriverInfo(scheme, target, origin, description=cls.description, kind=cls.kind,
                      path_help=cls.path_help, realtime_capable=cls.realtime_capable,
                      options=tuple(cls.all_options()))


def query_drivers() -> list[DriverInfo]:
    """Every driver with its description and static capabilities; opens no device."""
    out = [_describe(s, t, "builtin") for s, t in sorted(BUILTIN.items())]
    for name, ep in sorted(_plugins().items()):
        dist = getattr(getattr(ep, "dist", None), "name", None) or "plugin"
        out.append(_describe(name, ep.value, dist))
    return out
