"""The one rule every table of a report keeps: each row has its header's column count.

A table's column widths are derived from its header (a width per header name, 1fr for a
name not given), so a table that drops a column drops its width with it; a row of another
length, or a width list of another length, is an error, never a table whose cells wrap
diagonally.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

__all__ = ["TableShapeError", "check_rows", "column_widths"]


class TableShapeError(ValueError):
    """A table whose rows or widths do not have its header's column count."""


def check_rows(headers: Sequence[str], rows: Sequence[Sequence], what: str = "table") -> None:
    """Raise :class:`TableShapeError` unless every row has ``len(headers)`` cells.

    Parameters
    ----------
    headers : sequence of str
    rows : sequence of sequences
    what : str
        The table's name, for the message.
    """
    n = len(headers)
    for i, row in enumerate(rows):
        if len(row) != n:
            raise TableShapeError(
                f"{what}: row {i + 1} has {len(row)} cells, the header {n} columns "
                f"({', '.join(map(str, headers))})"
            )


def column_widths(
    headers: Sequence[str],
    widths: Mapping[str, str] | Sequence[str] | None,
    what: str = "table",
) -> list[str] | None:
    """The column widths of a table, one per header column.

    Parameters
    ----------
    headers : sequence of str
    widths : mapping header -> width, sequence of widths, or None
        A mapping gives a width per header name (``"1fr"`` for a name it lacks, and names it
        has that the header lacks are ignored: a dropped column drops its width). A sequence
        must have one width per column.
    what : str
        The table's name, for the message.

    Returns
    -------
    list of str or None
        None when no widths are given (equal columns).

    Raises
    ------
    TableShapeError
        For a sequence of widths of another length than the header.
    """
    if widths is None:
        return None
    if isinstance(widths, Mapping):
        return [str(widths.get(h, "1fr")) for h in headers]
    widths = [str(w) for w in widths]
    if len(widths) != len(headers):
        raise TableShapeError(
            f"{what}: {len(widths)} column widths for a header of {len(headers)} columns"
        )
    return widths
