"""The ``mobigrasp`` command."""

from mobigrasp.cli.main import main

__all__ = ["main"]
