"""The version of mascot (one place: the package, generated files and reports cite it)."""

__all__ = ["__version__"]

__version__ = "0.1.0"
