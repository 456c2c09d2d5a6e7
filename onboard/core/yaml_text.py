"""YAML text for the files this package writes (robot files, policy libraries): block style, with
short lists of scalars kept on one line so that node positions and cable lengths stay readable;
and `load_yaml`, the reader of the files it reads, which refuses a mapping that gives a key twice
(PyYAML would silently keep the last)."""

from __future__ import annotations

from typing import Any

import yaml


class _FlowListDumper(yaml.SafeDumper):
    """Lists of scalars in flow style, everything else in block style."""


def _represent_list(dumper: yaml.SafeDumper, value: list) -> yaml.Node:
    flow = all(not isinstance(v, (list, dict)) for v in value)
    return dumper.represent_sequence("tag:yaml.org,2002:seq", value, flow_style=flow)


_FlowListDumper.add_representer(list, _represent_list)


def dump_yaml(document: Any) -> str:
    """YAML text of `document`, keys in insertion order."""
    return yaml.dump(document, Dumper=_FlowListDumper, sort_keys=False, width=100)


class DuplicateKeyError(yaml.YAMLError):
    """A YAML mapping gives one key twice; the message names the key and both lines."""


class _UniqueKeyLoader(yaml.SafeLoader):
    """`yaml.SafeLoader` that refuses a key given twice in one mapping (merge keys `<<` aside)."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict:
        lines: dict = {}
        for key_node, _ in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge":
                continue
            key = self.construct_object(key_node, deep=True)
            try:
                first = lines.get(key)
            except TypeError:  # an unhashable key: SafeLoader's own error names it
                continue
            line = key_node.start_mark.line + 1
            if first is not None:
                raise DuplicateKeyError(f"key {key!r} is given twice (line {first} and line {line})")
            lines[key] = line
        return super().construct_mapping(node, deep=deep)


def load_yaml(text: str) -> Any:
    """The document of YAML (or JSON) `text`, as `yaml.safe_load`, but a key given twice in one mapping
    raises `DuplicateKeyError` (a `yaml.YAMLError`)."""
    return yaml.load(text, Loader=_UniqueKeyLoader)  # a SafeLoader: builds plain data only


def yaml_problem(error: yaml.YAMLError) -> str:
    """One line saying what is wrong in a YAML text and on which line (a parse or duplicate-key error)."""
    if isinstance(error, yaml.MarkedYAMLError) and error.problem:
        where = f" (line {error.problem_mark.line + 1})" if error.problem_mark is not None else ""
        return f"{error.problem}{where}"
    return str(error).splitlines()[0] if str(error) else "parse error"
