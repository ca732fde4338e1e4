"""The one exception type for bad input."""


class InputError(ValueError):
    """Bad input. The message names the file or field and the offending value.

    The CLI prints it as one line and exits with code 2.
    """

    def __init__(self, message: str, *, source: str | None = None):
        self.source = source
        super().__init__(f"{source}: {message}" if source else message)
