"""``python -m lightcheck.cli``: the same as the ``lightcheck`` command."""

from lightcheck.entry import run

run()
