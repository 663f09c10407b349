"""Result files written while a run goes, a block of rows at a time: CSV, ASAM MDF4, NPZ.

Every format holds the same rows (``time`` first, then the result's columns in order) with
every float exactly as computed, and the units and descriptions of the columns:

``csv`` (``result.csv``, the default)
    The FMI cross-check layout: one quoted header row, ``time`` first, comma separated.
    Every number is written in its shortest form that reads back to the same float
    (``float(text)`` and ``numpy.loadtxt`` give the computed value bit for bit); NaN is
    ``NaN``. The units go to the sidecar ``result.units.json`` (``{column: unit}``).
    The rows are formatted by polars (Rust) in a background thread that does not hold the
    GIL, so writing costs the stepping loop almost nothing.
``mdf4`` (``result.mf4``)
    ASAM MDF 4.10 through asammdf (``pip install ".[mdf]"``): one channel group, one channel
    per column with its unit and description, the master time as the time channel; the
    run's provenance (JSON) in the header comment. Opens in CANape, asammdf's viewer, ...
``npz`` (``result.npz``)
    One array per column (``numpy.load(path)["body_displacement"]``), plus ``units`` and
    ``descriptions`` (JSON strings) and ``metadata`` (the provenance, JSON). The rows go to
    a temporary binary file while the run goes and are assembled at the end, so memory
    stays bounded.

A writer's :meth:`~OutputFile.close` finishes the file whatever stopped the run, so an
error or an interruption leaves a complete, readable file of every row computed.
"""

from __future__ import annotations

import json
import queue
import tempfile
import threading
from pathlib import Path

import numpy as np
import polars as pl

from cosim.errors import ConfigurationError, CosimError

#: Output formats and their file names.
FILE_NAMES = {"csv": "result.csv", "mdf4": "result.mf4", "npz": "result.npz"}


def units_sidecar(csv_path: str | Path) -> Path:
    """The file beside a CSV result with the units of its columns (``result.units.json``)."""
    return Path(csv_path).with_suffix(".units.json")


class OutputFile:
    """One result file; ``columns`` are the names after ``time``."""

    def __init__(self, path: Path, columns: list[str], units: dict[str, str],
                 descriptions: dict[str, str], metadata: dict | None = None):
        self.path = Path(path)
        self.columns = list(columns)
        self.units = {"time": "s", **{c: units.get(c, "") for c in self.columns}}
        self.descriptions = {"time": "communication point t_k",
                             **{c: descriptions.get(c, "") for c in self.columns}}
        self.metadata = dict(metadata or {})
        self.path.parent.mkdir(parents=True, exist_ok=True)

    def write(self, block: np.ndarray) -> None:
        """Append rows (``time`` then the columns); ``block`` may be reused afterwards."""
        raise NotImplementedError

    def close(self) -> None:
        """Finish the file (safe to call twice)."""
        raise NotImplementedError


class CsvOutput(OutputFile):
    """``result.csv`` (see the module docstring); a background thread formats the rows."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._fh = self.path.open("wb")
        self._fh.write((",".join(f'"{n}"' for n in ["time", *self.columns]) + "\n").encode())
        self._names = ["time", *self.columns]
        self._queue: queue.Queue = queue.Queue(maxsize=2)  # bounded: two blocks in flight
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._drain, name="cosim-csv", daemon=True)
        self._thread.start()
        units_sidecar(self.path).write_text(json.dumps(self.units, indent=1) + "\n")

    def _drain(self) -> None:
        while True:
            block = self._queue.get()
            if block is None:
                return
            try:
                if self._error is None:
                    pl.DataFrame(block, schema=self._names, orient="row").write_csv(
                        self._fh, include_header=False, float_precision=None)
            except BaseException as exc:  # raised again in the caller's thread
                self._error = exc

    def _check(self) -> None:
        if self._error is not None:
            raise CosimError(f"Writing {self.path} failed: {self._error}") from self._error

    def write(self, block: np.ndarray) -> None:
        self._check()
        self._queue.put(np.array(block, dtype=float, copy=True))

    def close(self) -> None:
        if self._fh is None:
            return
        self._queue.put(None)
        self._thread.join()
        self._fh.close()
        self._fh = None
        self._check()


class NpzOutput(OutputFile):
    """``result.npz``: rows to a temporary binary file, assembled into arrays at the end."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._raw = tempfile.TemporaryFile(dir=self.path.parent, prefix=".result_", suffix=".raw")
        self._rows = 0

    def write(self, block: np.ndarray) -> None:
        block = np.ascontiguousarray(block, dtype=float)
        self._raw.write(block.tobytes())
        self._rows += len(block)

    def close(self) -> None:
        if self._raw is None:
            return
        self._raw.flush()
        width = 1 + len(self.columns)
        if self._rows:
            data = np.memmap(self._raw, dtype=float, mode="r", shape=(self._rows, width))
        else:
            data = np.empty((0, width))
        arrays = {name: data[:, i] for i, name in enumerate(["time", *self.columns])}
        np.savez(self.path, **arrays, units=np.array(json.dumps(self.units)),
                 descriptions=np.array(json.dumps(self.descriptions)),
                 metadata=np.array(json.dumps(self.metadata)))
        del data, arrays
        self._raw.close()
        self._raw = None


class Mdf4Output(OutputFile):
    """``result.mf4``: one channel group, extended block by block (asammdf)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        try:
            from asammdf import MDF  # an optional extra: imported only when MDF4 is asked for
        except ImportError:
            raise ConfigurationError("The mdf4 format needs asammdf: pip install "
                                     "\".[mdf]\" (or pip install asammdf).") from None
        self._mdf = MDF(version="4.10")
        self._group = None

    def write(self, block: np.ndarray) -> None:
        from asammdf import Signal

        block = np.array(block, dtype=float, copy=True)
        t = block[:, 0]
        if self._group is None:
            signals = [Signal(block[:, i + 1], t, name=name, unit=self.units[name],
                              comment=self.descriptions[name])
                       for i, name in enumerate(self.columns)]
            self._group = self._mdf.append(signals, comment="co-simulation result")
        else:
            self._mdf.extend(self._group, [(t, None)] + [(block[:, i + 1], None)
                                                         for i in range(len(self.columns))])

    def close(self) -> None:
        if self._mdf is None:
            return
        self._mdf.header.comment = (f"<HDcomment><TX>{_xml_text(json.dumps(self.metadata))}"
                                    f"</TX></HDcomment>")
        self._mdf.save(self.path, overwrite=True)
        self._mdf.close()
        self._mdf = None


def _xml_text(text: str) -> str:
    return text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


_WRITERS = {"csv": CsvOutput, "mdf4": Mdf4Output, "npz": NpzOutput}


def csv_file(path: str | Path):
    """The ``outputs`` argument of :func:`cosim.engine.master.run` that streams the result
    to the one CSV file ``path`` (units in ``result.units.json`` style beside it)."""
    return lambda columns, units, descriptions: [CsvOutput(Path(path), columns, units,
                                                           descriptions)]


def open_outputs(folder: str | Path, formats, columns: list[str], units: dict[str, str],
                 descriptions: dict[str, str], metadata: dict | None = None) -> list[OutputFile]:
    """One writer per format in ``formats`` (of :data:`FILE_NAMES`) into ``folder``."""
    unknown = [f for f in formats if f not in _WRITERS]
    if unknown:
        raise ConfigurationError(f"Unknown output format(s) {unknown}; use "
                                 f"{', '.join(_WRITERS)}.")
    return [_WRITERS[f](Path(folder) / FILE_NAMES[f], columns, units, descriptions, metadata)
            for f in dict.fromkeys(formats)]
