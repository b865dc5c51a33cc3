"""The ``rebound`` command line (Typer).  Thin: parse, call the library, format."""
