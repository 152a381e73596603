"""The package version (one home: the cache keys and ``pyproject.toml`` read it)."""

__version__ = "0.14.0"
