"""The one exception class the command line reports as bad input (exit code 2)."""


class BadInput(ValueError):
    """Input that cannot be used (a scene, an option, an output folder); the message
    names the key, the file or the option."""
