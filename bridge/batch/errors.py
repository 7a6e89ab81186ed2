"""The batch's errors: a bad suite (exit status 2), named with its file and field."""


class SuiteError(ValueError):
    """A suite that cannot be flown; the message names the file and the field."""
