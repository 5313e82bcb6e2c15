"""The command line: ``aecnav`` and its subcommands (thin: parse, load the config, call the rooms below)."""
