"""The one reader of a generated folder's header ``sc_teleop.h`` (codegen/api.py writes it).

The harness reads three things from it: the model the folder was emitted from
(``SCT_MODEL_NAME``, ``SCT_MODEL_SHA256``: harness.build.check_generated) and the function
table's order (``#define SCT_FN_<NAME> <index>``: the cross and embedded builds).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

HEADER = "sc_teleop.h"

_MODEL_NAME = re.compile(r'#define SCT_MODEL_NAME "([^"]*)"')
_MODEL_SHA256 = re.compile(r'#define SCT_MODEL_SHA256 "([0-9a-f]+)"')
_FUNCTION = re.compile(r"#define SCT_FN_(\w+) (\d+)")


@dataclass(frozen=True)
class Header:
    """What the harness reads of ``sc_teleop.h``; None (or empty) where the header lacks it."""

    model_name: str | None
    model_sha256: str | None
    #: function names in table order (lower case, as the C symbols ``sct_<p>_<name>``)
    functions: tuple[str, ...]


def parse_header(text: str) -> Header:
    """The fields of ``Header`` from the header's text."""
    name, sha = _MODEL_NAME.search(text), _MODEL_SHA256.search(text)
    found = sorted((int(i), n.lower()) for n, i in _FUNCTION.findall(text))
    return Header(name.group(1) if name else None, sha.group(1) if sha else None, tuple(n for _, n in found))


def read_header(generated: Path) -> Header:
    """``parse_header`` of ``generated``/sc_teleop.h; OSError when it cannot be read."""
    return parse_header((generated / HEADER).read_text())
