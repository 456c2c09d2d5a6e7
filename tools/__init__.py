"""Workstation tools. Importing the onboard package first pins BLAS threads (see onboard/__init__.py)."""

import tensegrity_roll.onboard  # noqa: F401
