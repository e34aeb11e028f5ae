"""The README: short, its example runs, and every relative link in it and in docs/ resolves."""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
DOCS = ROOT / "docs"
MAX_README_LINES = 200
MAX_EXAMPLE_LINES = 10  # statements after the imports

_PYTHON_BLOCK = re.compile(r"^```python\n(.*?)^```", re.DOTALL | re.MULTILINE)
_FENCE = re.compile(r"^```.*?^```", re.DOTALL | re.MULTILINE)
_LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")


def first_python_block(path: Path) -> str:
    """The first fenced ```python block of a Markdown file."""
    match = _PYTHON_BLOCK.search(path.read_text(encoding="utf-8"))
    assert match is not None, f"{path.name} has no ```python block"
    return match.group(1)


def relative_links(path: Path) -> list[str]:
    """The link and image targets of a Markdown file outside code blocks, minus URLs and anchors."""
    text = _FENCE.sub("", path.read_text(encoding="utf-8"))
    targets = [target.split("#", 1)[0] for target in _LINK.findall(text)]
    return [t for t in targets if t and not re.match(r"^[a-z][a-z0-9+.-]*:", t)]


def markdown_files() -> list[Path]:
    return [README, *sorted(DOCS.rglob("*.md"))]


def test_readme_is_short() -> None:
    n_lines = len(README.read_text(encoding="utf-8").splitlines())
    assert n_lines <= MAX_README_LINES, f"README.md has {n_lines} lines, at most {MAX_README_LINES}"


def test_readme_example_is_short_and_the_docs_quick_start_is_the_same() -> None:
    code = first_python_block(README)
    statements = [
        line
        for line in code.splitlines()
        if line.strip() and not line.startswith((" ", "import ", "from ", "#"))
    ]
    assert len(statements) <= MAX_EXAMPLE_LINES, statements
    assert first_python_block(DOCS / "index.md") == code


@pytest.mark.parametrize("path", markdown_files(), ids=lambda p: str(p.relative_to(ROOT)))
def test_relative_links_resolve(path: Path) -> None:
    missing = [t for t in relative_links(path) if not (path.parent / t).exists()]
    assert not missing, f"{path.relative_to(ROOT)} links to missing files: {missing}"


@pytest.mark.slow
def test_readme_example_runs(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)  # the example writes under runs/
    namespace: dict[str, object] = {"__name__": "readme_example"}
    exec(compile(first_python_block(README), "README.md", "exec"), namespace)
    run = namespace["run"]
    assert run.end_reason == "road_end"
    sigma = run.infos[-1]["hmm_similarity"]
    assert math.isfinite(sigma) and sigma > 0
    assert (tmp_path / "runs" / "example" / "stan-v0").is_dir()
