"""Run specs, config.yaml files and run keys as earlier harness versions wrote them, read as the current ones.

Earlier versions held one system input at the top level of a run spec (``vocab``, merged into the system's
parameters when the run started) and recorded it at the top level of config.yaml (``vocabulary``: path, sha256
and facts). It is now a parameter of the systems that take it and one of the run's resolved inputs. The run key
keeps a slot of its own for that parameter, so that the keys of earlier runs (and the finished runs a sweep skips)
stay the same.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

#: Spec fields of earlier versions that are now system parameters of the same name.
SPEC_FIELDS_NOW_PARAMS = ("vocab",)
#: config.yaml fields of earlier versions that are now entries of ``resolved_inputs`` of the same name.
CONFIG_FIELDS_NOW_INPUTS = ("vocabulary",)
#: Facts an entry of ``resolved_inputs`` keeps beside its path and sha256 (an earlier entry had them at its top).
INPUT_FACT_KEYS = ("k", "levels")


def upgrade_spec(data: Any) -> Any:
    """A run spec mapping with each field of :data:`SPEC_FIELDS_NOW_PARAMS` moved into ``params`` as an absolute
    path (it replaced the parameter of the same name, as the run did); a None value is dropped. Anything else is
    returned as is."""
    if not isinstance(data, dict) or not any(name in data for name in SPEC_FIELDS_NOW_PARAMS):
        return data
    params = data.get("params", {})
    if not isinstance(params, dict):
        return data  # refused by the validation, naming params
    data, params = dict(data), dict(params)
    for name in SPEC_FIELDS_NOW_PARAMS:
        value = data.pop(name, None)
        if value is not None:
            params[name] = str(Path(value).expanduser().resolve())
    if params or "params" in data:
        data["params"] = params
    return data


def upgrade_config(data: Any) -> Any:
    """A config.yaml mapping with each field of :data:`CONFIG_FIELDS_NOW_INPUTS` moved into ``resolved_inputs``
    (its facts beside path and sha256 under ``details``); a None value is dropped."""
    if not isinstance(data, dict) or not any(name in data for name in CONFIG_FIELDS_NOW_INPUTS):
        return data
    data = dict(data)
    inputs = dict(data.get("resolved_inputs") or {})
    for name in CONFIG_FIELDS_NOW_INPUTS:
        value = data.pop(name, None)
        if isinstance(value, dict) and "details" not in value:
            value = {k: v for k, v in value.items() if k not in INPUT_FACT_KEYS} | {
                "details": {k: value[k] for k in INPUT_FACT_KEYS if k in value}}
        if value is not None:
            inputs.setdefault(name, value)
    data["resolved_inputs"] = inputs
    return data


def key_slots(params: dict[str, Any]) -> tuple[dict[str, Any], dict[str, str | None]]:
    """``(params without the parameters that were spec fields, the key's slot for each of them)``: the slot holds
    the value as text, None when unset, as the key of an earlier version did."""
    rest = {k: v for k, v in params.items() if k not in SPEC_FIELDS_NOW_PARAMS}
    return rest, {name: str(params[name]) if params.get(name) else None for name in SPEC_FIELDS_NOW_PARAMS}
