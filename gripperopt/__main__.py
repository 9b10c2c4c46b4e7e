"""``python -m gripperopt``: the ``gripperopt`` command."""

from gripperopt._src.cli.main import main

main()
