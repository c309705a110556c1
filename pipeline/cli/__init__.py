"""The ``swaylab`` command line: a thin shell over the library.

Each subcommand lives in its own module ``pipeline.cli.cmd_<name>`` exposing
``register(subparsers) -> None`` (adds its parser and sets ``func=run``) and
``run(args) -> int``. :mod:`pipeline.cli.main` discovers them from :data:`COMMANDS`.
"""
