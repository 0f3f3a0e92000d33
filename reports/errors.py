"""Errors of the reports package (kept apart so the command line can import them cheaply)."""


class ReportError(RuntimeError):
    """A results folder the report cannot be made from."""
