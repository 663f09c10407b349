"""Streaming results: the file written while running, determinism, streaming metrics."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.engine.experiment import Experiment
from cosim.engine.master import run
from cosim.engine.outputs import CsvOutput, csv_file
from cosim.engine.recorder import Recorder
from cosim.engine.results import read_csv
from cosim.metrics.accumulator import compute_metrics
from cosim.roads import make_road

pytestmark = pytest.mark.integration


def test_streamed_file_equals_the_in_memory_result_and_is_deterministic(plant_fmu, tmp_path):
    """Checklist 19: the same configuration gives a bitwise identical result file."""
    experiment = Experiment(road=make_road("iso8608-C", duration=20.0), stop_time=20.0)
    first = run(plant_fmu, experiment, outputs=csv_file(tmp_path / "a.csv"))
    second = run(plant_fmu, experiment, outputs=csv_file(tmp_path / "b.csv"),
                 keep_in_memory=False)
    first.to_csv(tmp_path / "c.csv")
    a, b, c = ((tmp_path / n).read_bytes() for n in ("a.csv", "b.csv", "c.csv"))
    assert a == b == c
    assert second.metadata["rows"] == 20001 and len(second.time) == 0
    # Metrics accumulated chunk by chunk while running equal those of the whole arrays.
    whole = compute_metrics(first)
    for key, value in second.metrics.items():
        if isinstance(value, float):
            np.testing.assert_allclose(value, whole[key], rtol=1e-12, err_msg=key)
        else:
            assert value == whole[key], key


def _csv(path):
    return CsvOutput(path, ["a", "b"], {}, {})


def test_recorder_flushes_every_row_on_close(tmp_path):
    rec = Recorder(["a", "b"], outputs=[_csv(tmp_path / "r.csv")], keep_in_memory=False,
                   chunk_rows=7)
    for k in range(30):
        rec.append(k * 0.1, [k, -k])
    rec.close()
    data = read_csv(tmp_path / "r.csv")
    assert data["a"].tolist() == list(range(30))
    # %.16g keeps 16 significant digits: within one unit in the last place.
    np.testing.assert_allclose(data["time"], np.arange(30) * 0.1, rtol=5e-16, atol=0)


def test_recorder_blocks_and_rows_give_the_same_file(tmp_path):
    rows = np.column_stack([np.arange(20) * 0.1, np.arange(20.0), -np.arange(20.0)])
    by_row = Recorder(["a", "b"], outputs=[_csv(tmp_path / "rows.csv")], chunk_rows=6)
    for row in rows:
        by_row.append(row[0], row[1:])
    by_row.close()
    by_block = Recorder(["a", "b"], outputs=[_csv(tmp_path / "blocks.csv")], chunk_rows=6)
    by_block.append(rows[0, 0], rows[0, 1:])  # a pending row is written before the block
    by_block.extend(rows[1:13])
    by_block.extend(rows[13:])
    by_block.close()
    assert (tmp_path / "rows.csv").read_text() == (tmp_path / "blocks.csv").read_text()
    assert by_block.rows_written == 20
    np.testing.assert_array_equal(by_block.arrays()[1]["b"], -np.arange(20.0))


def test_recorder_refuses_a_block_of_the_wrong_width():
    rec = Recorder(["a", "b"])
    with pytest.raises(ValueError, match="needs 3 columns"):
        rec.extend(np.zeros((4, 2)))
