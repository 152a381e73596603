"""The package version (one home: the cache keys and ``pyproject.toml`` read it)."""

__version__ = "0.15.0"
