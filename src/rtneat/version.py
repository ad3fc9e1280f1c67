"""rtneat's version, below every layer: what checkpoints and sweeps record (`rtneat.__version__`)."""

__version__ = "0.1.0"
