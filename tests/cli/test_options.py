"""The shared option types of the commands and benchmark scripts."""

from __future__ import annotations

import argparse

import pytest

from drive_il.cli.options import parse_seed_list, seed_list


def test_a_seed_list_is_distinct_non_negative_integers_in_order():
    assert parse_seed_list("3,0,200012") == [3, 0, 200012]


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("0,x", "'0,x': expected comma-separated integers, e.g. 0,1,2"),
        ("", "'': expected comma-separated integers, e.g. 0,1,2"),
        ("1,1", "'1,1': expected distinct seeds, none negative"),
        ("-1", "'-1': expected distinct seeds, none negative"),
    ],
)
def test_a_bad_seed_list_names_itself_and_what_is_wrong(text, message):
    with pytest.raises(ValueError, match=f"^{message}$"):
        parse_seed_list(text)
    with pytest.raises(argparse.ArgumentTypeError, match=f"^{message}$"):
        seed_list(text)
