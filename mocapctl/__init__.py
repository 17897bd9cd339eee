"""mocapctl: streaming Unix-style filters over a motion-capture hardware abstraction layer."""

__version__ = "0.1.0"
