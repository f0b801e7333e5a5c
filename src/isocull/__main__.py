"""``python -m isocull`` is the ``isocull`` command."""

from isocull.cli.main import entry

entry()
