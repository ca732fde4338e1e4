"""The one exception type for bad input, and the reading of input text files."""
from pathlib import Path


class InputError(ValueError):
    """Bad input. The message names the file or field and the offending value.

    The CLI prints it as one line and exits with code 2.
    """

    def __init__(self, message: str, *, source: str | None = None):
        self.source = source
        super().__init__(f"{source}: {message}" if source else message)


def read_text(path) -> str:
    """The text of an input file (a study, a cases table, a building), which must be UTF-8.

    A leading byte order mark is dropped: it says the file is UTF-8, which is what is read
    (TOML would take it for a stray character). Other encodings are refused, not guessed.
    """
    data = Path(path).read_bytes()
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[:exc.start].count(b"\n") + 1
        raise InputError(f"not UTF-8 text (byte 0x{data[exc.start]:02x} on line {line}); "
                         "save the file as UTF-8", source=str(path)) from None
