"""Configuration files: the shipped YAML is a ROS 2 params file, and the same file feeds the CLI.

    /**/drill_twin:
      ros__parameters:
        bit:
          wob_n: 20000.0

Plain nested YAML (without the node/ros__parameters levels) is accepted too. Keys are those of
:class:`drill_twin.core.params.Config`; an unknown key or a bad value is a :class:`ParameterError`.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

import yaml

from . import __version__
from .core.derived import follow_survey_name
from .core.errors import ParameterError
from .core.params import Config, validate
from .core.settings import flatten_mapping, nested, replace_dotted

NODE_NAME = "drill_twin"
#: The params-file section: the node ``drill_twin`` in any namespace (``-r __ns:=/rig7`` keeps it matching).
PARAMS_SECTION = "/**/drill_twin"


def package_share() -> Path:
    """The package's data directory: the source tree's root, or ``<prefix>/share/drill_twin`` when installed
    (search order: :mod:`drill_twin.core.shipped`)."""
    from .core.shipped import share_dir

    return share_dir()


def default_config_path() -> Path:
    return package_share() / "config" / "default.yaml"


def parameters_section(doc: Any, path: str) -> Mapping[str, Any]:
    """The settings mapping of a params file (any single node section) or of a plain nested YAML mapping."""
    if doc is None:
        return {}
    if not isinstance(doc, Mapping):
        raise ParameterError(path, type(doc).__name__, "a YAML mapping of settings")
    for node_key, body in doc.items():
        if isinstance(body, Mapping) and "ros__parameters" in body:
            if len(doc) != 1:
                raise ParameterError(path, list(doc), f"a single node section ('{NODE_NAME}' or '/**')")
            params = body["ros__parameters"]
            return params if isinstance(params, Mapping) else {}
        break
    return doc


def load_config(path: str | Path | None = None, overrides: Mapping[str, Any] | None = None) -> Config:
    """Read a YAML file (default: the shipped default.yaml), apply dotted ``overrides`` and validate."""
    p = Path(path) if path is not None else default_config_path()
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise ParameterError("--config", str(p), "a readable YAML file", exc.strerror or str(exc)) from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw.count(b"\n", 0, exc.start) + 1
        raise ParameterError("--config", str(p), "a UTF-8 YAML file",
                             f"byte {exc.start} on line {line} is not UTF-8") from None
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark is not None else "unknown line"
        raise ParameterError(str(p), where, "valid YAML", str(getattr(exc, "problem", exc))) from None
    values = flatten_mapping(parameters_section(doc, str(p)))
    from_file = follow_survey_name(replace_dotted(Config(), values), Config())
    cfg = follow_survey_name(replace_dotted(from_file, overrides or {}), from_file)  # well.name follows well.survey
    return validate(cfg)


def parse_set(items: list[str] | None) -> dict[str, str]:
    """``["bit.wob_n=3e4", ...]`` -> ``{"bit.wob_n": "3e4"}`` (types are coerced against the settings)."""
    out: dict[str, str] = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ParameterError("--set", item, "key=value, e.g. bit.wob_n=30000")
        out[key.strip()] = value.strip()
    return out


def dump_yaml(cfg: Config, ros_params_file: bool = True) -> str:
    """The full resolved configuration as YAML (a loadable params file, with the package version as a comment)."""
    body: dict[str, Any] = nested(cfg)
    doc: Any = {PARAMS_SECTION: {"ros__parameters": body}} if ros_params_file else body
    return f"# drill_twin {__version__} resolved configuration\n" + yaml.safe_dump(doc, sort_keys=False)


def annotated_yaml(cfg: Config | None = None) -> str:
    """A ROS params file of ``cfg`` (default: the defaults) with each setting's unit, range and description."""
    import dataclasses

    from .core.settings import spec_of

    cfg = cfg or Config()
    lines = [f"# drill_twin {__version__} configuration: a ROS 2 params file, also read by `drill-twin --config`.",
             "# Every key is documented in docs/MODEL.md; units are SI unless the name says otherwise.",
             f"{PARAMS_SECTION}:", "  ros__parameters:"]

    def emit(obj, indent):
        for f in dataclasses.fields(obj):
            value = getattr(obj, f.name)
            pad = " " * indent
            if dataclasses.is_dataclass(value):
                lines.append(f"{pad}{f.name}:")
                emit(value, indent + 2)
                continue
            spec = spec_of(f)
            text = yaml.safe_dump(value, default_flow_style=True).strip().removesuffix("...").strip()
            note = f"  # {spec.doc}; {spec.range_text()}" if spec else ""
            lines.append(f"{pad}{f.name}: {text}{note}")

    emit(cfg, 4)
    return "\n".join(lines) + "\n"
