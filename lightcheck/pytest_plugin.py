"""pytest plugin for lightcheck (registered through the ``pytest11`` entry point)."""
