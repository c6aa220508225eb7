"""fswlog.view.compare: --compare texts as replay variants."""

from __future__ import annotations

import pytest

from fswlog import view
from fswlog.errors import ParameterError
from fswlog.view.compare import variants


def test_parse_compare():
    v = view.parse_compare("twin.K_i=800,1200")
    assert [x.suffix for x in v] == ["K_i_800", "K_i_1200"]
    assert [x.assignment for x in v] == ["twin.K_i=800", "twin.K_i=1200"]
    v = view.parse_compare(["twin.K_p=0.15", "controller.T_corr_k=-5,2.5"])
    assert [x.suffix for x in v] == ["K_p_0p15", "T_corr_k_m5", "T_corr_k_2p5"]
    with pytest.raises(ParameterError, match="expected section.key=V1,V2"):
        view.parse_compare("twin.K_i")
    with pytest.raises(ParameterError, match="expected section.key=V1,V2"):
        view.parse_compare("twin.K_i=800,")
    with pytest.raises(ParameterError, match=r"--compare 'twin.K_x=1': unknown key 'K_x'"):
        view.parse_compare("twin.K_x=1")
    with pytest.raises(ParameterError, match="given twice"):
        view.parse_compare("twin.K_i=800,800")


def test_variants_keeps_parsed_ones_and_parses_texts():
    parsed = view.parse_compare("twin.K_i=800,1200")
    assert variants(parsed) == parsed
    assert variants(["twin.K_i=800,1200"]) == parsed
    assert variants("twin.K_i=800,1200") == parsed
    assert variants(None) == () and variants([]) == ()
