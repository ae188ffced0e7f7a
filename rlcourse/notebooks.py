"""Executing notebooks with Jupyter (nbclient) and keeping committed notebooks free of outputs."""

from __future__ import annotations

import os
import time
from contextlib import contextmanager
from pathlib import Path

import nbformat


@contextmanager
def _environment(**values: str):
    saved = {k: os.environ.get(k) for k in values}
    os.environ.update(values)
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def execute(
    path: Path, *, timeout: int = 600, env: dict[str, str] | None = None
) -> tuple[nbformat.NotebookNode, float]:
    """Run a notebook top to bottom in a fresh kernel (working folder: the notebook's own); returns the
    executed notebook and the seconds it took. Raises ``nbclient.exceptions.CellExecutionError`` on a
    failing cell."""
    from nbclient import NotebookClient

    path = Path(path).resolve()
    nb = nbformat.read(path, as_version=4)
    client = NotebookClient(
        nb, timeout=timeout, kernel_name="python3", resources={"metadata": {"path": str(path.parent)}}
    )
    start = time.perf_counter()
    with _environment(
        MPLBACKEND="module://matplotlib_inline.backend_inline", RLCOURSE_NOTEBOOK=str(path), **(env or {})
    ):
        client.execute()
    return nb, time.perf_counter() - start


def has_outputs(nb: dict) -> bool:
    return any(
        c.get("outputs") or c.get("execution_count") for c in nb.get("cells", []) if c.get("cell_type") == "code"
    )


MATHJAX_CONFIG = "TeX-AMS_CHTML-full,Safe"  # nbconvert's own default configuration of MathJax 2


def _local_mathjax(folder: Path) -> str:
    """MathJax (from the installed jupyter-server-mathjax) copied beside the HTML once; its relative URL."""
    import shutil

    import jupyter_server_mathjax

    target = folder / "mathjax"
    if not (target / "MathJax.js").is_file():
        shutil.copytree(Path(jupyter_server_mathjax.__file__).parent / "static", target, dirs_exist_ok=True)
    return f"mathjax/MathJax.js?config={MATHJAX_CONFIG}"


def write_html(nb: nbformat.NotebookNode, path: Path) -> None:
    """The notebook as HTML whose formulas render offline: MathJax is served from a folder beside it."""
    from nbconvert import HTMLExporter

    path = Path(path)
    body, _ = HTMLExporter(mathjax_url=_local_mathjax(path.parent)).from_notebook_node(nb)
    path.write_text(body)
