"""One module per file format: every reader and writer of the project's files lives here."""
