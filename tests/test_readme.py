"""The README's Python examples run, so the documentation cannot drift from the code."""

import contextlib
import io
import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def _python_blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)


def test_readme_starts_with_the_two_commands():
    text = README.read_text()
    first_block = re.search(r"```bash\n(.*?)```", text, flags=re.S).group(1).strip().splitlines()
    assert first_block == ["bash install.sh && .venv/bin/dexmove sim dryrun", ".venv/bin/python -m pytest -q -n 2"]
    ci = (README.parent / ".ci" / "run").read_text()
    assert "bash install.sh" in ci and first_block[1] in ci


def test_readme_python_examples_run_and_print_what_they_say():
    blocks = _python_blocks()
    assert blocks
    for code in blocks:
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            exec(compile(code, "README.md", "exec"), {})
        expected = [line.split("#", 1)[1].strip() for line in code.splitlines() if line.startswith("print(")]
        printed = out.getvalue().strip().splitlines()
        assert printed == expected


def test_readme_shows_the_dry_run_gif_and_it_is_small():
    text = README.read_text()
    m = re.search(r"!\[[^\]]*\]\((docs/images/[^)]+\.gif)\)", text)
    assert m, "the README shows no GIF"
    gif = README.parent / m.group(1)
    assert gif.exists() and 10_000 < gif.stat().st_size < 1_000_000
    assert text.index(m.group(0)) < text.index("## What DexMove is")  # on the first screen
