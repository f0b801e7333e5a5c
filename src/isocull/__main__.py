"""``python -m isocull`` is the ``isocull`` command."""

from isocull.cli import entry

entry()
