"""The package version (one place; the root package, the CLI and generated headers read it)."""

__version__ = "0.1.0"

__all__ = ["__version__"]
