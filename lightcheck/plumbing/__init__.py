"""Process plumbing for the front doors (floor 2, imports nothing else of it): the signal
handlers (``interrupts``, installed by ``lightcheck.entry`` before the CLI is imported) and the
progress lines (``progress``, the CLI's and the report's)."""
