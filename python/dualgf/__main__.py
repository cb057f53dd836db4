"""``python -m dualgf``."""

from dualgf.cli import run

run()
