"""The command line, ``isocull <verb>``: every argparse parser and ``main`` entry point.

* :mod:`~isocull.cli.main` — ``run``, ``report``, ``reproduce``, ``bench``, ``demo``, ``robots``, ``coarse-fine``;
  ``main(argv) -> int`` (exit code 2 for bad input) and the console script ``entry``;
* :mod:`~isocull.cli.haptics` — ``device`` and ``haptics`` (datasheet, corner test, demo, viewer).
"""
