"""ezr: biped walking patterns by Eulerian ZMP Resolution."""

__version__ = "0.1.0"
