"""The time records of gridded forcing across files, sorted and checked. Units: s.

:func:`index_records` puts the records of every file in time order and refuses what would mix
or invent data: two records at the same time whose data differ (in one file or in two), two
files whose records interleave over the same times, and a gap between consecutive records
longer than ``max_gap`` (default :data:`GAP_FACTOR` times the median record spacing), across
which the step would interpolate linearly. Records at the same time with the same data (e.g.
the last hour of one day's file repeated as the first of the next) are kept once.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from floedem.errors import InputError

GAP_FACTOR = 3.0
"""Default longest gap between consecutive records, in median record spacings."""


@dataclass(frozen=True)
class RecordIndex:
    """Where each record is, in time order: file number, index along its time axis, stamp."""

    file: np.ndarray
    step: np.ndarray
    stamps: np.ndarray


def stamp_text(stamp: np.datetime64) -> str:
    """A datetime64 as 'YYYY-MM-DDThh:mm:ss'."""
    return str(np.datetime_as_string(stamp, unit="s"))


def index_records(
    stamps: Sequence[np.ndarray],
    files: Sequence[Path],
    same_data: Callable[[int, int, int, int], bool],
    what: str,
    max_gap: float | None = None,
) -> RecordIndex:
    """The records of all files in time order, duplicates of the same data dropped.

    Args:
        stamps: each file's record times (datetime64[ns]), in the file's order.
        files: the files, for messages.
        same_data: ``same_data(file_a, step_a, file_b, step_b)``: whether two records hold
            the same values.
        what: the kind of field ("wind", ...), for messages.
        max_gap: longest allowed time (s) between consecutive records; None:
            :data:`GAP_FACTOR` times their median spacing.

    Raises InputError naming the files and the times for differing duplicates, interleaved
    files and gaps.
    """
    file = np.concatenate([np.full(len(s), f, dtype=np.int64) for f, s in enumerate(stamps)])
    step = np.concatenate([np.arange(len(s), dtype=np.int64) for s in stamps])
    times = np.concatenate([np.asarray(s, dtype="datetime64[ns]") for s in stamps])
    order = np.argsort(times, kind="stable")
    file, step, times = file[order], step[order], times[order]
    _check_interleaving(stamps, files, what)
    new = np.concatenate([[True], np.diff(times) > np.timedelta64(0, "ns")])
    first = np.flatnonzero(new)
    for k in np.flatnonzero(~new):
        keep = first[np.searchsorted(first, k, side="right") - 1]
        if not same_data(int(file[keep]), int(step[keep]), int(file[k]), int(step[k])):
            raise InputError(_duplicate_message(files, file[keep], file[k], times[k], what))
    index = RecordIndex(file[new], step[new], times[new])
    _check_gaps(index, files, what, max_gap)
    return index


def _duplicate_message(
    files: Sequence[Path], a: int, b: int, stamp: np.datetime64, what: str
) -> str:
    if a == b:
        place = f"{str(files[a])!r} has two records"
    else:
        place = f"{str(files[a])!r} and {str(files[b])!r} both have a record"
    return (
        f"{what} files: {place} at {stamp_text(stamp)} with different data; floedem will not "
        "choose between them: give one record per time (remove the duplicate, or the file "
        "from another source)"
    )


def _check_interleaving(stamps: Sequence[np.ndarray], files: Sequence[Path], what: str) -> None:
    """InputError if two files have records over the same span of time but at no common time
    (two sources, e.g. an analysis and a forecast, would alternate)."""
    used = [f for f, s in enumerate(stamps) if len(s)]
    first = {f: stamps[f].min() for f in used}
    last = {f: stamps[f].max() for f in used}
    for i, a in enumerate(used):
        for b in used[i + 1 :]:
            start, end = max(first[a], first[b]), min(last[a], last[b])
            if start >= end:
                continue
            inside_a = stamps[a][(stamps[a] >= start) & (stamps[a] <= end)]
            inside_b = stamps[b][(stamps[b] >= start) & (stamps[b] <= end)]
            if len(inside_a) and len(inside_b) and not np.intersect1d(inside_a, inside_b).size:
                raise InputError(
                    f"{what} files: {str(files[a])!r} and {str(files[b])!r} both cover "
                    f"{stamp_text(start)} to {stamp_text(end)}, with records at different "
                    "times; their records would alternate between two sources: give files "
                    "that follow one another in time"
                )


def _check_gaps(
    index: RecordIndex, files: Sequence[Path], what: str, max_gap: float | None
) -> None:
    """InputError at the first gap between records longer than ``max_gap`` (s)."""
    spacing = np.diff(index.stamps) / np.timedelta64(1, "s")
    if len(spacing) == 0:
        return
    median = float(np.median(spacing))
    limit = GAP_FACTOR * median if max_gap is None else float(max_gap)
    long = np.flatnonzero(spacing > limit)
    if not long.size:
        return
    k = int(long[0])
    rule = (
        f"{GAP_FACTOR:g} times the median spacing of {median / 3600.0:.6g} h"
        if max_gap is None
        else f"max_gap {limit / 3600.0:.6g} h"
    )
    others = f" ({long.size} such gaps in all)" if long.size > 1 else ""
    raise InputError(
        f"{what} files: {spacing[k] / 3600.0:.6g} h without a record between "
        f"{stamp_text(index.stamps[k])} ({str(files[index.file[k]])!r}) and "
        f"{stamp_text(index.stamps[k + 1])} ({str(files[index.file[k + 1]])!r}), more than "
        f"{rule}{others}; the forcing would be interpolated across it: give the missing "
        "records, or allow longer gaps with max_gap (forcing key max_gap_hours)"
    )
