"""The ``harness`` command line: thin typer commands over the library API."""
