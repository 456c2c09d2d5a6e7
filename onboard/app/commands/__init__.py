"""Subcommands of the `tensegrity` command line, one module each.

Each module defines `HELP`, `add_arguments(parser)` and `run(args) -> int` and imports only what
building the parser needs at module level; the work's imports happen inside `run`.
"""
