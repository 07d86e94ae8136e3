"""The README stays true: every Python snippet followed by an output block prints that output."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

README = Path(__file__).parent.parent / "README.md"


def snippets() -> list[tuple[str, str]]:
    """(code, expected output) pairs: a ```python block immediately followed by a ``` block."""
    blocks = re.findall(r"```(\w*)\n(.*?)```", README.read_text(), flags=re.S)
    return [
        (code, blocks[j + 1][1].strip())
        for j, (lang, code) in enumerate(blocks[:-1])
        if lang == "python" and blocks[j + 1][0] == ""
    ]


@pytest.mark.parametrize("code,expected", snippets())
def test_readme_snippet_prints_its_output(code, expected, tmp_path):
    """The snippet runs (in a scratch folder) and prints exactly the README's output."""
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, timeout=120
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == expected
