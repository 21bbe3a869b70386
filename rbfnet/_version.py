"""The package version, in a module of its own so that any layer can name it (``rbfnet.__version__``)."""

__version__ = "0.1.0"
