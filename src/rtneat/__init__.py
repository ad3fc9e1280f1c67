"""rtneat: real-time NEAT (rtNEAT) neuroevolution."""

__version__ = "0.1.0"
