"""Process plumbing for the front doors (floor 2, imports nothing else of it): the signal
handlers (``interrupts``, installed by ``lightcheck.entry`` before the CLI is imported), the
progress lines (``progress``, the CLI's and the report's), and a spawned worker's set-up
(``workers``, the report's pool's and the lab's background processes')."""
