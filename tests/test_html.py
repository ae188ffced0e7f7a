"""Executed notebooks as HTML read completely offline: formulas render with a MathJax copied beside them."""

import re

import nbformat

from rlcourse.notebooks import write_html


def test_html_loads_mathjax_from_beside_it_not_the_network(tmp_path):
    nb = nbformat.v4.new_notebook(
        cells=[nbformat.v4.new_markdown_cell("$$\\delta = r + \\gamma Q(s', a') - Q(s, a)$$")]
    )
    write_html(nb, tmp_path / "lecture.html")
    html = (tmp_path / "lecture.html").read_text()
    scripts = re.findall(r'<script[^>]+src="([^"]*MathJax[^"]*)"', html, flags=re.I)
    assert scripts, "the page loads no MathJax"
    assert all(not s.startswith(("http:", "https:", "//")) for s in scripts), scripts
    assert (tmp_path / scripts[0].split("?")[0]).is_file()
