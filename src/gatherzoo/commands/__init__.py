"""Command-line commands: each module has ``configure(parser)`` and ``run(args) -> int``."""
