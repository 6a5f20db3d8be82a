"""The version of mechtol, in one place: the package's face, the CLI's ``--version`` and the report's provenance."""

__version__ = "0.1.0"
