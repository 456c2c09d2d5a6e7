"""YAML text for the files this package writes (robot files, policy libraries): block style, with
short lists of scalars kept on one line so that node positions and cable lengths stay readable."""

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
