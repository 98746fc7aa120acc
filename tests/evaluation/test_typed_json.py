"""Reading JSON into the report's dataclasses: types checked, one line naming file and field."""

from __future__ import annotations

import math
from dataclasses import dataclass

import pytest

from drive_il.evaluation.typed_json import RunFolderError, parse


@dataclass(frozen=True)
class Inner:
    n: int
    share: float


@dataclass(frozen=True)
class Outer:
    name: str
    inner: Inner
    pairs: tuple[tuple[float, float], ...]
    by_name: dict[str, float]
    maybe: int | None
    flag: bool = False


GOOD = {"name": "a", "inner": {"n": 3, "share": None}, "pairs": [[0, 1.5]], "by_name": {"x": 2}, "maybe": None,
        "unknown": "ignored"}  # fmt: skip


def test_a_good_document_becomes_typed_values():
    out = parse(Outer, GOOD, "f.json")
    assert out.name == "a" and out.inner.n == 3 and math.isnan(out.inner.share)  # null float is NaN
    assert (
        out.pairs == ((0.0, 1.5),) and out.by_name == {"x": 2.0} and out.maybe is None and out.flag is False
    )


@pytest.mark.parametrize(
    "change, message",
    [
        ({"inner": {"n": 2.5, "share": 0.1}}, "f.json: inner.n: expected an integer, got 2.5"),
        ({"inner": {"share": 0.1}}, "f.json: inner.n: missing"),
        ({"pairs": [[1, 2, 3]]}, r"f.json: pairs\[0\]: expected 2 values, got 3"),
        ({"by_name": {"x": "fast"}}, "f.json: by_name.x: expected a number, got 'fast'"),
        ({"flag": 1}, "f.json: flag: expected true/false, got 1"),
        ({"name": None}, "f.json: name: expected a string, got None"),
        ({"maybe": True}, "f.json: maybe: expected a number, got True"),
    ],
)
def test_a_malformed_field_is_one_line_naming_it(change, message):
    with pytest.raises(RunFolderError, match=message.replace("f.json", r"f\.json")):
        parse(Outer, GOOD | change, "f.json")


def test_not_an_object_and_a_missing_required_field():
    with pytest.raises(RunFolderError, match=r"f\.json: expected an object, got list"):
        parse(Outer, [], "f.json")
    with pytest.raises(RunFolderError, match=r"f\.json: name: missing"):
        parse(Outer, {k: v for k, v in GOOD.items() if k != "name"}, "f.json")
