"""Subcommands of the ``pneumo-twin`` command line, one module each."""
