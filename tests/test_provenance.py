"""A result names the command line that made it and the source it ran from."""

from __future__ import annotations

import re

from drive_il.provenance import command_line, source_commit


def test_the_command_line_is_quoted_for_a_shell():
    assert (
        command_line(["run", "highway", "--out", "logs/my run"]) == "drive-il run highway --out 'logs/my run'"
    )


def test_the_commit_is_this_checkout_s():
    assert re.fullmatch(r"[0-9a-f]{12}(\+dirty)?|unknown", source_commit())
