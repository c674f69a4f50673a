"""Errors a user can cause and fix; the CLI prints them without a traceback."""


class FisheyeFollowError(Exception):
    """Base class of the errors that mean "your input is wrong", not "the code is wrong"."""


class CalibrationFormatError(FisheyeFollowError):
    """A calib_results.txt file that does not follow OCamCalib's format.

    The message names the file, the line (1-based; 0 when the problem is the file as a whole) and
    what was expected there.
    """

    def __init__(self, path: str, line: int, expected: str, found: str | None = None):
        self.path, self.line, self.expected, self.found = str(path), int(line), expected, found
        where = f"{self.path}:{self.line}" if self.line > 0 else self.path
        msg = f"{where}: expected {expected}"
        if found is not None:
            msg += f", found {found}"
        super().__init__(msg)
