"""Frequency response functions from Universal File Format dataset 58 (optional: pyuff).

The header says which quantity a record holds: ordinate over denominator data type
8/13 displacement/force is receptance, 11/13 mobility, 12/13 accelerance, and 13/8
force/displacement dynamic stiffness. The function type must be 4 (frequency response
function) and the abscissa frequency (type 18).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from optirotor.spec.errors import ProblemError

FREQUENCY_RESPONSE = 4
FREQUENCY_ABSCISSA = 18
QUANTITY_OF_TYPES = {(8, 13): "receptance", (11, 13): "mobility", (12, 13): "accelerance",
                     (13, 8): "dynamic_stiffness"}


def read_uff58(path: Path, record: int = 1) -> tuple[np.ndarray, np.ndarray, str]:
    """(frequency_hz, complex values, quantity) of dataset-58 record ``record`` (from 1).

    Raises
    ------
    ProblemError
        Naming the file and record when pyuff is missing, the file has no such record, or
        the record is not a complex frequency response of a known quantity.
    """
    file = str(path)
    try:
        import pyuff
    except ImportError:
        raise ProblemError("reading UFF files needs the optional extra: "
                           "pip install 'optirotor[uff]'", file) from None
    try:
        sets = pyuff.UFF(file).read_sets()
    except Exception as exc:  # noqa: BLE001 - pyuff raises many kinds on a broken file
        # the kind only: pyuff's messages can quote the file's lines
        raise ProblemError(f"cannot read it as a UFF file ({type(exc).__name__})",
                           file) from None
    records = [s for s in (sets if isinstance(sets, list) else [sets]) if s.get("type") == 58]
    if not 1 <= record <= len(records):
        raise ProblemError(f"has {len(records)} dataset-58 records; record {record} asked", file)
    data = records[record - 1]
    where = f"record {record}"
    if data.get("func_type") != FREQUENCY_RESPONSE:
        raise ProblemError(f"{where}: function type {data.get('func_type')} is not a "
                           f"frequency response function (valid: {FREQUENCY_RESPONSE})", file)
    if data.get("abscissa_spec_data_type") != FREQUENCY_ABSCISSA:
        raise ProblemError(f"{where}: abscissa data type {data.get('abscissa_spec_data_type')} "
                           f"is not frequency (valid: {FREQUENCY_ABSCISSA})", file)
    types = (data.get("ordinate_spec_data_type"), data.get("orddenom_spec_data_type"))
    if types not in QUANTITY_OF_TYPES:
        valid = ", ".join(f"{a}/{b} {q}" for (a, b), q in QUANTITY_OF_TYPES.items())
        raise ProblemError(f"{where}: ordinate/denominator data types {types[0]}/{types[1]} "
                           f"are not a known quantity (valid: {valid})", file)
    values = np.asarray(data["data"])
    if not np.iscomplexobj(values):
        raise ProblemError(f"{where}: the data are real; a frequency response needs complex "
                           "values (ordinate data type 5 or 6)", file)
    frequency = np.asarray(data.get("x", ()), dtype=float)
    if frequency.shape != values.shape or values.ndim != 1:
        raise ProblemError(f"{where}: {frequency.size} abscissa values but {values.size} "
                           "ordinate values; the record is truncated or malformed", file)
    return frequency, values.astype(complex), QUANTITY_OF_TYPES[types]
