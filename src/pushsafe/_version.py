"""The version of pushsafe: a leaf module, so every module can take it without a knot.

``pyproject.toml`` states the same string (``tests/core/test_api.py`` checks that
the two agree).
"""

__all__ = ["__version__"]

__version__ = "0.1.0"
