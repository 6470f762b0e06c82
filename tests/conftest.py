"""Fixtures shared by every test folder."""

from tests.browser import browser

__all__ = ["browser"]
