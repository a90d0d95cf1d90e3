"""The version of modrobot (one place: read by the package, the build backend and reports)."""

__version__ = "0.1.0"
