"""mkdocs hook: the docstrings' Sphinx roles (``:class:`X```) rendered as plain code."""

import re

ROLE = re.compile(r":(?:class|meth|func|mod|attr|data|obj|exc):(<code>)")


def on_page_content(html, **kwargs):
    return ROLE.sub(r"\1", html)
