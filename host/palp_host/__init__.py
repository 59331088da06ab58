"""palp-host: the host half of the palp pneumatic palpation simulator."""

__version__ = "0.1.0"
