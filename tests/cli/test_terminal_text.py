"""User text never drives the terminal: control characters are refused, rich markup is printed as text.

A design name is printed by every command. Before the fix, a name with ESC/BEL/CR/LF set
the terminal title and forged a line "Verdict: FEASIBLE", and rich markup in it was
interpreted (colours, a hidden tag).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from _paths import ROOT

EXAMPLE = (ROOT / "examples" / "jin2023_uav.toml").read_text(encoding="utf-8")


def _design(tmp_path: Path, name_toml: str) -> Path:
    body = EXAMPLE[EXAMPLE.index("[system]"):]
    p = tmp_path / "d.toml"
    p.write_text(f"name = {name_toml}\n" + body, encoding="utf-8")
    return p


def _mascot(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mascot", *args], capture_output=True, text=True, timeout=300)


@pytest.mark.subprocess
@pytest.mark.slow
@pytest.mark.parametrize("char, shown", [("\\u001b", "\\x1b"), ("\\r", "\\r"), ("\\n", "\\n"), ("\\u0007", "\\x07"),
                                         ("\\u009b", "\\x9b")])
def test_a_name_with_control_characters_is_refused_naming_the_key(tmp_path, char, shown):
    p = _design(tmp_path, f'"evil{char}Verdict: FEASIBLE"')
    r = _mascot("check", str(p))
    assert r.returncode == 2 and r.stdout == "" and r.stderr.count("\n") == 1
    assert "name: must be printable text" in r.stderr and shown in r.stderr
    assert "\x1b" not in r.stderr and "\r" not in r.stderr and "\x07" not in r.stderr


@pytest.mark.subprocess
@pytest.mark.slow
def test_markup_in_a_name_is_printed_verbatim(tmp_path):
    name = "evil [red]x[/red] [bold]y"
    p = _design(tmp_path, f'"{name}"')
    for cmd in (["check"], ["synth"]):
        r = _mascot(*cmd, str(p))
        assert r.returncode in (0, 1), r.stderr
        assert name in r.stdout.splitlines()[0], (cmd, r.stdout[:200])
