"""Notebooks run as tests: every cell of every notebook under notebooks/ executes, twice in a row
in the same folder (a notebook a user reruns must not trip over its own first run), every cell
that draws shows its figure, and nothing warns on stderr (no TqdmWarning, no backend message)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

NOTEBOOKS = sorted((Path(__file__).resolve().parents[1] / "notebooks").glob("*.ipynb"))
#: a cell that draws: pyplot, rbfnet.plots, or a displayed image
DRAWS = re.compile(r"plt\.subplots|plots\.\w+\(|display\(Image")


def _source(cell) -> str:
    return cell.source if isinstance(cell.source, str) else "".join(cell.source)


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_notebook_runs_twice_and_shows_its_figures(path, tmp_path):
    import nbformat
    from nbclient import NotebookClient

    nb = nbformat.read(path, as_version=4)
    for cell in nb.cells:  # outputs are stripped in git; a notebook with outputs is a mistake
        assert not cell.get("outputs"), f"{path.name}: commit notebooks with outputs stripped"
    drawing = [i for i, c in enumerate(nb.cells) if c.cell_type == "code" and DRAWS.search(_source(c))]
    assert drawing, f"{path.name}: no cell draws a figure"
    for run in (1, 2):
        done = nbformat.read(path, as_version=4)
        # a bound per cell, not a speed test: the quickstart's training cell passed 300 s when the whole
        # suite ran beside two CPU hogs on a slow day (433 s measured beside four; about 60 s idle)
        NotebookClient(
            done, timeout=900, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}
        ).execute()
        for i in drawing:
            outs = done.cells[i].outputs
            assert any("image/png" in o.get("data", {}) for o in outs), (
                f"{path.name} run {run}: cell {i} draws but shows no image ({_source(done.cells[i])[:80]!r})"
            )
        for i, c in enumerate(done.cells):
            err = "".join(o.get("text", "") for o in c.get("outputs", []) if o.get("name") == "stderr")
            assert "Warning" not in err, f"{path.name} run {run}: cell {i} warns: {err[:300]}"


def test_there_is_a_notebook():
    assert NOTEBOOKS
