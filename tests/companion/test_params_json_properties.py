"""Property tests of the parameters' JSON (the flight log's record of PilotParams)."""

from __future__ import annotations

import dataclasses
import json

import pytest
from hypothesis import given
from hypothesis import strategies as st

from companion.core.params import ParamError, PilotParams
from companion.flightlog import schema as s
from tests.support.strategies import pilot_params, properties


@properties(150)
@given(pilot_params())
def test_any_parameters_survive_json_text_exactly(params: PilotParams) -> None:
    text = s.dumps(s.params_to_json(params))
    assert s.params_from_json(json.loads(text)) == params


@properties(100)
@given(pilot_params(), st.data())
def test_a_field_missing_from_an_older_log_reads_as_its_default(
        params: PilotParams, data: st.DataObject) -> None:
    recorded = s.params_to_json(params)
    section = data.draw(st.sampled_from([f.name for f in dataclasses.fields(PilotParams)
                                         if isinstance(recorded[f.name], dict)]))
    name = data.draw(st.sampled_from(sorted(recorded[section])))
    del recorded[section][name]
    default = getattr(type(getattr(params, section))(), name)
    try:
        expected = dataclasses.replace(
            params, **{section: dataclasses.replace(getattr(params, section), **{name: default})})
    except ParamError:  # the default breaks a check against another field: the log is bad too
        with pytest.raises(ParamError):
            s.params_from_json(recorded)
        return
    assert s.params_from_json(recorded) == expected
