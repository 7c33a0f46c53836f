"""Case folders: the boundary where a case is read, converted and checked once.

A case is one vehicle model, its test sections, the measured track of each section and
the measured signals (``docs/case-format.md``)::

    case.toml          configuration
    sections.csv       id, zone, start_m, end_m, speed_kmh, radius_m, cant_mm, ...
    track/<id>.csv     distance-indexed track channels covering lead-in and section
    measured/<id>.csv  time-indexed measured signals of the section proper

``.parquet`` may replace ``.csv`` for track and measured files; measured files may also
be MDF4 (``.mf4``, asammdf: ``railval[mdf]``) or TDMS (``.tdms``, npTDMS:
``railval[tdms]``), and sections may be cut from whole-run recordings
(``[recordings]``).

* :mod:`railval.case.model`: the frozen dataclasses (:class:`Case`, :class:`Section`, ...);
* :mod:`railval.case.read`: :func:`load_case` (typed, unknown keys refused) and the
  data-file readers;
* :mod:`railval.case.measured`: a section's measured signals, read at their own units
  and rates and cut from a recording (:func:`read_measured_data`);
* :mod:`railval.case.check`: :func:`check_case`, the data files and the FMU mapping.
"""

from railval.case.check import CaseCheck, check_case, design_table
from railval.case.measured import MeasuredData, read_measured, read_measured_data
from railval.case.model import SECTION_COLUMNS, Case, CaseError, Section, SignalSpec
from railval.case.read import load_case, read_table, read_track

__all__ = [
    "SECTION_COLUMNS",
    "Case",
    "CaseCheck",
    "CaseError",
    "MeasuredData",
    "Section",
    "SignalSpec",
    "check_case",
    "design_table",
    "load_case",
    "read_measured",
    "read_measured_data",
    "read_table",
    "read_track",
]
