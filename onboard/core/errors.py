"""The package's error base: every error a user can cause derives from `TensegrityError`.

The command line prints such errors as one line naming the problem, without a traceback.
"""


class TensegrityError(ValueError):
    """Bad input or an impossible request, with a message that names the problem."""
