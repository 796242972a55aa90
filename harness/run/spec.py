"""A run specification resolved from what a user gives: a config file, a params file, ``key=value`` settings and
flags, in increasing precedence.

- ``config``: a run directory's ``config.yaml`` (its ``spec`` section) or a RunSpec mapping (YAML or JSON).
- ``params_file``: a mapping of system parameters (YAML or JSON); its keys update the config's ``params``.
- ``sets``: ``key=value`` items, values parsed as YAML scalars; ``input.KEY=value`` goes to the input options,
  every other key updates the system parameters.
- flags: ``system``, ``dataset``, ``backend``, ``timeout_s``, ``memory_limit_mb``, ``out_root`` replace the
  config's values when given, ``calibration`` its ``input.calibration``; ``rerun=True`` and ``appearance=False``
  switch those on or off.

An unknown key is refused naming the file (or ``--set``) and the field it came from. Parameter values are
checked by the system's runner when the run starts (:func:`harness.run.api.execute_run`).
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Any

from harness.errors import ConfigError, HarnessError, closest
from harness.run.legacy import upgrade_spec
from harness.run.model import RunSpec, default_backend
from harness.run.systems import canonical_system, get_runner

SET_OPTION = "--set"
INPUT_PREFIX = "input."


def load_mapping(path: Path, what: str) -> dict[str, Any]:
    """The mapping in the YAML or JSON file ``path`` (JSON is YAML); ConfigError naming the file when it is
    missing, not UTF-8, not YAML/JSON (with line and column), gives a key twice, holds an integer too long to read or
    is not a mapping. ``what`` names the file's role."""
    import yaml

    from harness.formats.textfile import read_text_file
    from harness.formats.yamlio import load_yaml, yaml_error_key, yaml_problem

    text = read_text_file(path, what, ConfigError, expected=f"a YAML or JSON {what} file")
    try:
        data = load_yaml(text)
    except yaml.YAMLError as exc:
        raise ConfigError(yaml_problem(exc).replace("valid YAML", "valid YAML/JSON"), file=path,
                          field=yaml_error_key(exc)) from None  # fmt: skip
    if not isinstance(data, dict):
        raise ConfigError("expected a mapping", file=path, expected=f"a {what} mapping of key: value")
    return data


def parse_sets(items: Iterable[str]) -> tuple[dict[str, Any], dict[str, Any]]:
    """``key=value`` items -> (system params, input options); ``input.KEY=...`` goes to the input options. Values
    are parsed as YAML scalars (``3000`` int, ``1.2`` float, ``true`` bool, ``[320,240]`` list); text that is not
    YAML stays text; an empty value is None; an integer too long to convert is refused naming the key."""
    import yaml

    from harness.formats.yamlio import NumberTooLongError, load_yaml

    params: dict[str, Any] = {}
    inputs: dict[str, Any] = {}
    for item in items:
        key, sep, raw = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ConfigError(f"'{item}' is not key=value", field=SET_OPTION, expected="e.g. --set n_features=3000")
        try:
            value = load_yaml(raw) if raw.strip() else None
        except NumberTooLongError as exc:
            raise ConfigError(str(exc.problem), field=f"{SET_OPTION} {key}", expected="a shorter number") from None
        except yaml.YAMLError:
            value = raw
        if key.startswith(INPUT_PREFIX):
            inputs[key[len(INPUT_PREFIX) :]] = value
        else:
            params[key] = value
    return params, inputs


def config_spec(path: Path) -> dict[str, Any]:
    """The RunSpec mapping of a config file: a run directory's config.yaml (its ``spec``) or a RunSpec mapping,
    without its ``repeat``. Any other mapping, and any key RunSpec does not have, is refused naming the file."""
    return _config_spec(path)[0]


def _config_spec(path: Path) -> tuple[dict[str, Any], str]:
    """:func:`config_spec` and the prefix of its fields in the file (``spec.`` for a run directory's config)."""
    data = load_mapping(path, "config")
    known = set(RunSpec.model_fields)
    prefix = ""
    if "spec" in data:
        spec = data["spec"]
        if not isinstance(spec, dict):
            raise ConfigError("'spec' is not a mapping", file=path, field="spec", expected="a RunSpec mapping")
        base, prefix = dict(upgrade_spec(spec)), "spec."
    else:
        if not known & set(data):
            keys = ", ".join(sorted(map(str, data))[:8])
            near = next((closest(str(k), known) for k in data if closest(str(k), known)), "")
            raise ConfigError(
                f"not a run config: it has none of the RunSpec keys (it has {keys})", file=path,
                expected="a run directory's config.yaml or a mapping with system, dataset, params, ...",
                hint=near or "see `harness run --help`",
            )  # fmt: skip
        base = dict(upgrade_spec(data))
    unknown = [str(k) for k in base if k not in known]
    if unknown:
        hint = closest(unknown[0], known) or "valid keys: " + ", ".join(RunSpec.model_fields)
        raise ConfigError("unknown key", file=path, field=prefix + unknown[0], hint=hint)
    for key in ("params", "input"):
        if key in base and not isinstance(base[key], dict):
            raise ConfigError(f"'{key}' is not a mapping", file=path, field=prefix + key, expected="key: value pairs")
    base.pop("repeat", None)
    return base, prefix


def _check_param_keys(system: str, params: dict[str, Any], file: Path | None, field_prefix: str) -> None:
    """Refuse a parameter the system does not have, naming where it came from (``file`` or ``--set``)."""
    fields = get_runner(system).Params.model_fields
    for key in params:
        if key not in fields:
            raise ConfigError(f"{system} has no parameter '{key}'", file=file, field=field_prefix + str(key),
                              expected="one of: " + ", ".join(fields),
                              hint=closest(str(key), fields) or None)  # fmt: skip


def resolve_run_spec(
    *,
    config: Path | None = None,
    params_file: Path | None = None,
    sets: Iterable[str] = (),
    system: str | None = None,
    dataset: str | None = None,
    backend: str | None = None,
    timeout_s: float | None = None,
    memory_limit_mb: int | None = None,
    out_root: Path | None = None,
    rerun: bool = False,
    appearance: bool = True,
    repeat: int = 0,
    calibration: Path | None = None,
) -> RunSpec:
    """The :class:`RunSpec` of a config file, a params file, ``key=value`` settings and flags (see the module).

    ``backend`` defaults to the config's, else the system's first backend (docker for the classic systems).
    Raises ConfigError (RunnerError for an unknown system) naming the file or option and the field."""
    base, prefix = _config_spec(config) if config is not None else ({}, "")
    origin: dict[str, Path | None] = {key: config for key in base}  # top-level key -> the file it came from
    input_origin: dict[str, Path | None] = {str(k): config for k in base.get("input", {})}
    flags = {"system": system, "dataset": dataset, "backend": backend, "timeout_s": timeout_s,
             "memory_limit_mb": memory_limit_mb, "out_root": out_root}  # fmt: skip
    for key, value in flags.items():
        if value is not None:
            base[key], origin[key] = value, None
    if rerun:
        base["rerun"], origin["rerun"] = True, None
    if not appearance:
        base["appearance"], origin["appearance"] = False, None
    missing = [k for k in ("system", "dataset") if not base.get(k)]
    if missing and config is not None:
        raise ConfigError(f"the run config names no {' and no '.join(missing)}", file=config, field=missing[0],
                          hint=f"add it to the file or pass --{missing[0]}")  # fmt: skip
    if missing:
        raise ConfigError("--system and --dataset are required (or --config)", field="--" + missing[0])
    try:
        name = canonical_system(str(base["system"]), field="--system" if system else prefix + "system")
    except HarnessError as exc:
        if system:
            raise
        raise type(exc)(exc.message, file=config, field=exc.field, expected=exc.expected, hint=exc.hint) from None
    base["system"] = name
    params: dict[str, Any] = dict(base.get("params") or {})
    _check_param_keys(name, params, config, prefix + "params.")
    if params_file is not None:
        from_file = load_mapping(params_file, "params")
        _check_param_keys(name, from_file, params_file, "")
        params.update(from_file)
    set_params, set_inputs = parse_sets(sets)
    _check_param_keys(name, set_params, None, f"{SET_OPTION} ")
    params.update(set_params)
    base["params"] = params
    base["input"] = {**(base.get("input") or {}), **set_inputs}
    input_origin.update(dict.fromkeys(set_inputs))
    if calibration is not None:  # --calibration FILE: short for --set input.calibration=FILE, over both
        base["input"]["calibration"], input_origin["calibration"] = str(calibration), None
    base.setdefault("backend", default_backend(name))
    base["repeat"] = repeat
    try:
        return RunSpec.from_dict(base)
    except HarnessError as exc:
        field = exc.field or ""
        head, _, rest = field.partition(".")
        source = input_origin.get(rest.split(".")[0]) if head == "input" and rest else origin.get(head)
        if source is None:
            raise
        raise type(exc)(exc.message, file=source, field=field, expected=exc.expected, hint=exc.hint) from None


INPUT_OPTION = "--input"


def declared_inputs(system: str) -> tuple[str, ...]:
    """The inputs ``system`` declares (:attr:`harness.run.declaration.SystemDeclaration.inputs`): names of its
    parameters that hold a file it reads besides the sequence."""
    return get_runner(system).declaration.inputs


def check_input_name(system: str, name: str, file: str | Path | None, field: str) -> None:
    """Refuse an input ``system`` does not declare, naming ``field`` (in ``file``) and the inputs it declares."""
    declared = declared_inputs(system)
    if name not in declared:
        expected = "one of: " + ", ".join(declared) if declared else f"none: {system} declares no inputs"
        raise ConfigError(f"{system} has no input '{name}'", file=file, field=field, expected=expected,
                          hint=closest(name, declared) or None)  # fmt: skip


def parse_input_items(items: Iterable[str], option: str = INPUT_OPTION) -> dict[str, Path]:
    """``NAME=PATH`` items -> {NAME: absolute PATH} (a later item replaces an earlier one of the same name); an item
    without a name or a path is refused naming ``option``."""
    inputs: dict[str, Path] = {}
    for item in items:
        name, sep, raw = item.partition("=")
        if not sep or not name.strip() or not raw.strip():
            raise ConfigError(f"'{item}' is not NAME=PATH", field=option, expected=f"e.g. {option} vocab=ORBvoc.txt")
        inputs[name.strip()] = Path(raw.strip()).expanduser().resolve()
    return inputs


def with_inputs(spec: RunSpec, inputs: dict[str, Path], option: str = INPUT_OPTION) -> RunSpec:
    """``spec`` with each declared input ``NAME: PATH`` set: the system parameter NAME takes the absolute PATH,
    over any value the config, params file or ``--set`` gave; an input the system does not declare is refused
    naming ``option`` and the inputs it declares."""
    for name in inputs:
        check_input_name(spec.system, name, None, f"{option} {name}")
    paths = {name: str(Path(path).expanduser().resolve()) for name, path in inputs.items()}
    return spec.model_copy(update={"params": {**spec.params, **paths}})

