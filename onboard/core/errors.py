"""The package's error base: every error a user can cause derives from `TensegrityError`.

The command line prints such errors as one line naming the problem, without a traceback.
"""


class TensegrityError(ValueError):
    """Bad input or an impossible request, with a message that names the problem."""


class DeviceFaultError(TensegrityError):
    """A device that does not answer or refuses to start (a silent board or IMU): the command
    line prints one line naming it and exits with status 3 (`onboard.app.exit_codes.DEVICE_FAULT`)."""
