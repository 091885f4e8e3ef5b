"""One exception type for bad input: its message is the one line a user sees."""


class InputError(Exception):
    """Bad user input (a file, field, frame or name); the CLI prints it and exits non-zero."""
