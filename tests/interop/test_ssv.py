"""SSP parameter set files (.ssv): written and read back to the same typed values, and
bad files refused with the reason."""

from __future__ import annotations

import pytest

from cosim.errors import ConfigurationError
from cosim.interop.ssp import NS, read_ssv, write_ssv


def test_a_parameter_set_reads_back_to_the_same_values(tmp_path):
    values = {"K": 0.1 + 0.2, "k_s": 7.123456789012345e-05, "coupling_delay_steps": 1,
              "delay_compensation": False, "law": "ft"}
    path = write_ssv(tmp_path / "set.ssv", values, "ft tuned", "made by: cosim tune --seed 0")
    back = read_ssv(path)
    assert back == values
    assert [type(v) for v in back.values()] == [type(v) for v in values.values()]
    text = path.read_text()
    assert NS["ssv"] in text and 'name="ft tuned"' in text
    assert 'description="made by: cosim tune --seed 0"' in text
    assert '<ssv:Real value="0.30000000000000004" />' in text


def test_bad_parameter_set_files_are_refused(tmp_path):
    with pytest.raises(ConfigurationError, match="must end in .ssv"):
        write_ssv(tmp_path / "set.xml", {"K": 1.0}, "x")
    with pytest.raises(ConfigurationError, match="Cannot read the parameter set"):
        read_ssv(tmp_path / "missing.ssv")
    other = tmp_path / "other.ssv"
    other.write_text("<root/>")
    with pytest.raises(ConfigurationError, match="is not an SSP parameter set"):
        read_ssv(other)
    bad = tmp_path / "bad.ssv"
    bad.write_text(f'<ssv:ParameterSet xmlns:ssv="{NS["ssv"]}" version="1.0" name="b">'
                   '<ssv:Parameters><ssv:Parameter name="K"><ssv:Real value="soft"/>'
                   '</ssv:Parameter></ssv:Parameters></ssv:ParameterSet>')
    with pytest.raises(ConfigurationError, match="malformed parameter"):
        read_ssv(bad)
