"""The exit statuses of ``cosim`` (in a module of their own, light to import, so that the
entry point handles Ctrl-C before any heavy import).

0 success; 1 a failure while running (an FMU failed, a run of a sweep failed), after
writing what was computed; 2 a user mistake (bad options, files, settings), before
anything runs; 130 interrupted (Ctrl-C), after writing what was computed.
"""

EXIT_OK, EXIT_FAILED, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130
