"""MkDocs hook: show the docstrings' Sphinx roles (:class:`~a.b.C`) as plain code (``C``).

The docstrings are written for Sphinx; mkdocstrings renders them as Markdown, where a role would
stay as literal text (":class:" before the code span). The role is dropped; a leading ``~`` keeps
only the last dotted component, as Sphinx does.
"""

from __future__ import annotations

import re
from typing import Any

_ROLE = re.compile(r":(?:py:)?(?:class|func|meth|mod|attr|data|exc|obj|const|ref):<code>(~?)([^<]*)</code>")


def _plain(match: re.Match[str]) -> str:
    short, target = match.groups()
    return f"<code>{target.rsplit('.', 1)[-1] if short else target}</code>"


def on_page_content(html: str, **_: Any) -> str:
    """Replace every rendered role by its code span."""
    return _ROLE.sub(_plain, html)
