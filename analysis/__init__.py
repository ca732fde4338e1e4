"""Everything around the engine: buildings, records, runs, the CLI."""
